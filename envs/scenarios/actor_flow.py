"""A stream of cars from a source to a sink at a fixed speed: scenario_runner's ``ActorFlow``
(``atomic_behaviors.py``), which leaderboard 2.0's junction-turn scenarios send across the ego.

A car appears at the source whenever the last one is more than ``spawn_dist`` from it
(``spawn_dist`` drawn from ``interval`` again after each car), drives at exactly ``speed``
(``enable_constant_velocity``), seeing neither lights, signs nor anyone, and is removed at the sink (or when it has left the sink's lane). With
``initial`` the way from the source to the sink starts filled at that spacing (the junction
itself left free). Once any car of the flow has hit something, every car of it drives by the
ordinary rules from then on (LB2.0 turns their constant velocity off and lets them see other
vehicles).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["ActorFlow"]

SPAWN_ROOM = 7.0  # [m] a car appears only when nobody is this close behind the source


class ActorFlow:
    """Cars from ``(entry, source_s)`` through ``connector`` to ``(exit_lane, sink_s)``.

    Args:
        world: The world.
        entry: The source's lane.
        source_s: Where on it the cars appear [m].
        connector: The movement they take through the junction.
        exit_lane: The sink's lane (the connector's successor).
        sink_s: Where on it they are removed [m].
        speed: Their speed [m/s].
        interval: ``(min, max)`` spacing the next car is drawn from [m].
        initial: Start with the way filled.
        actors: The list the cars are appended to (the scenario's ``actors``).
    """

    def __init__(
        self,
        world: World,
        entry: int,
        source_s: float,
        connector: int,
        exit_lane: int,
        sink_s: float,
        speed: float,
        interval: tuple[float, float],
        initial: bool,
        actors: list,
    ) -> None:
        self.world = world
        self.entry, self.source_s = entry, source_s
        self.connector, self.exit_lane, self.sink_s = connector, exit_lane, sink_s
        self.speed = speed
        self.interval = interval
        self.cars = actors
        self.rules = False  # whether its cars drive by the ordinary rules (after a crash)
        self._next_gap = self._draw()
        if initial:
            self._fill()

    def _draw(self) -> float:
        return float(self.world.rng.uniform(*self.interval))

    def _spawn(self, lane: int, s: float):
        v = self.world.traffic.new_vehicle(
            lane, s, speed=self.speed, desired_speed=self.speed, next_connector=self.connector
        )
        v.ignores_rules = v.constant_speed = not self.rules
        self.cars.append(v)
        return v

    def _fill(self) -> None:
        """Cars every drawn gap from the sink back to the source, junction excepted."""
        table = self.world.town.table
        s = self.sink_s - self._draw()
        while s > 0.0:
            self._spawn(self.exit_lane, s)
            s -= self._draw()
        s = float(table.length[self.entry]) - self._draw()
        while s >= self.source_s:
            self._spawn(self.entry, s)
            s -= self._draw()

    def step(self) -> None:
        """Remove the cars past the sink, let a new one in when there is room."""
        traffic = self.world.traffic
        for v in [c for c in self.cars if c in traffic.vehicles]:
            past = v.lane_uid == self.exit_lane and v.s >= self.sink_s
            gone = v.lane_uid not in (self.entry, self.connector, self.exit_lane)
            if past or gone:
                traffic.remove_vehicle(v)
        if not self.rules and any(
            v.crashed_until > self.world.time for v in self.cars if v in traffic.vehicles
        ):
            self.rules = True
            for v in self.cars:
                v.ignores_rules = v.constant_speed = False
        on_entry = [v.s - self.source_s for v in traffic.vehicles if v.lane_uid == self.entry]
        ahead = min((d for d in on_entry if d >= 0.0), default=np.inf)
        behind = min((-d for d in on_entry if d < 0.0), default=np.inf)
        if ahead > self._next_gap and behind > SPAWN_ROOM:
            self._spawn(self.entry, self.source_s)
            self._next_gap = self._draw()
