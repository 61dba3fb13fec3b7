"""A crossing vehicle that ignores its light or its duty to give way, timed to meet the ego:
what :class:`~.opposite_vehicle_running_red_light.OppositeVehicleRunningRedLight` and
:class:`~.opposite_vehicle_taking_priority.OppositeVehicleTakingPriority` share.

Benchmark v2's ``S7``-``S10`` (kept for leaderboard-2.0-style suites; LB1.0 scripts no actor at
junctions). At junction ``junction`` (route order) a vehicle is released ``lead`` route metres
before the ego enters it, placed on an approach whose movement crosses the ego's so that, both
keeping their speeds, their centres meet in the middle of the conflict zone: a collision course
only for an ego that does not react.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE, Conflict
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError

__all__ = ["JunctionRunner", "RunnerConfig", "runner_candidates"]

RUNNER_MIN_S = 5.0  # [m] a runner starts at least this far into its approach lane...
RUNNER_LINE_GAP = 3.0  # [m] ... and at least this far before its stop line
# Background vehicles within these margins of a runner's footprint are removed when it appears.
RUNNER_CLEAR_LENGTH = 1.0
RUNNER_CLEAR_WIDTH = 0.5


@dataclass(frozen=True)
class RunnerConfig:
    """Speed and timing of a junction runner (a definition's ``speed`` or ``lead`` wins).

    Attributes:
        speed: The crossing vehicle's speed [m/s].
        lead: It is released this many route metres before the ego enters the junction [m].
        min_ego_speed: It is timed for an ego at least this fast [m/s].
    """

    speed: float = 8.0
    lead: float = 30.0
    min_ego_speed: float = 4.0


class JunctionRunner(Scenario):
    """A rule-breaking crossing vehicle at junction ``junction`` of the route."""

    fields = ("junction", "speed", "lead")
    required = ("junction",)
    move: str | None = None  # the runner's movement (None: any from a side arm)
    control: str = ""  # "signal" or "unsignalised"
    config = RunnerConfig()

    @property
    def at(self) -> float:
        return self._junction_start() - float(self.spec.get("lead", self.config.lead))

    def _junction_start(self) -> float:
        return float(self.route.dense_s[self.route.junction_spans()[self.spec["junction"]][0]])

    def plan(self) -> None:
        k = self.spec.get("junction")
        route, town = self.route, self.town
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(route.junctions):
            raise ValueError(
                f"{self.name} needs 'junction' (0..{len(route.junctions) - 1}), got {k!r}"
            )
        control = town.junctions[route.junctions[k][0]].control
        if (control == "signal") != (self.control == "signal"):
            raise ValueError(
                f"{self.name} needs a {self.control} junction, junction {k} is {control}"
            )
        if not runner_candidates(town, route, k, self.move, self.control == "signal"):
            raise ScenarioSetupError(f"{self.name}: no movement at junction {k} crosses the ego's")

    def start(self, progress) -> None:
        """Release the runner, timed to meet the ego in the middle of the conflict zone."""
        world, town = self.world, self.town
        k = self.spec["junction"]
        zone, runner_conn = runner_candidates(
            town, self.route, k, self.move, self.control == "signal"
        )[0]
        cfg = self.config
        speed = float(self.spec.get("speed", cfg.speed))
        ego_dist = self._junction_start() - progress.s
        v_ego = max(world.ego.speed, cfg.min_ego_speed)
        t_meet = (ego_dist + 0.5 * (zone.start + zone.end)) / v_ego
        lane = town.lane_info[runner_conn].predecessors[0]
        length = town.table.length[lane]
        back = speed * t_meet - 0.5 * (zone.other_start + zone.other_end)  # before its stop line
        s = float(np.clip(length - back, RUNNER_MIN_S, length - RUNNER_LINE_GAP))
        v = world.traffic.new_vehicle(
            lane, s, speed=speed, desired_speed=speed, next_connector=runner_conn
        )
        v.ignores_rules = True
        self._clear_spawn_area(v)
        self.actors = [v]

    def _clear_spawn_area(self, runner) -> None:
        """Remove background vehicles the runner would appear inside (solids never overlap)."""
        traffic = self.world.traffic
        area = footprint(runner)
        area = Footprint(
            area.x,
            area.y,
            area.yaw,
            area.half_length + RUNNER_CLEAR_LENGTH,
            area.half_width + RUNNER_CLEAR_WIDTH,
        )
        for other in list(traffic.vehicles):
            if other is not runner and penetration(area, footprint(other)).depth > 0.0:
                traffic.remove_vehicle(other)


def runner_candidates(
    town, route, k: int, move: str | None, signalised: bool
) -> list[tuple[Conflict, int]]:
    """Connectors a runner can take to cut across the ego's movement at junction ``k``.

    ``(conflict zone on the ego's connector, runner connector)``, preferring traffic from the
    ego's right, then its left, as CARLA's junction scenarios do. ``move`` restricts the
    runner's movement; without it (priority violations) any movement from a side arm.
    """
    info = town.lane_info
    _j, arm, conn = route.junctions[k]
    junction = town.junctions[route.junctions[k][0]]
    out = []
    for c in junction.connectors:
        ci = info[c]
        if ci.from_arm == arm or (move is not None and ci.movement != move):
            continue
        if not signalised and ci.from_arm == OPPOSITE[arm]:
            continue  # crossing traffic comes from the side
        zone = next(
            (z for z in junction.conflicts.get(conn, ()) if z.other == c and z.kind != "diverge"),
            None,
        )
        if zone is not None:
            out.append((zone, c))
    right = CCW_NEXT[arm]  # the arm on the right of a driver approaching from ``arm``
    out.sort(key=lambda zc: (info[zc[1]].from_arm != right, zc[1]))
    return out
