"""The ego turns at a junction across a stream of traffic it must find a gap in: what leaderboard
2.0's :mod:`~.junction_left_turn` and :mod:`~.junction_right_turn` classes share
(scenario_runner ``signalized_junction_left_turn.py``, ``signalized_junction_right_turn.py``).

At the first junction after the trigger (where the route turns the class's way): a flow of cars
(:class:`~.actor_flow.ActorFlow`, at ``flow_speed``, default 20 m/s, one every
``source_dist_interval``, default 25–50 m) goes straight through from the opposite entry (left
turn) or the entry on the ego's left (right turn, its rightmost lane), from ``source_factor ×
flow_speed`` metres before the junction to ``sink_factor × flow_speed`` metres past it. At the
trigger the junction, the ego's entry and the flow's lanes are cleared of background vehicles
(``HandleJunctionScenario``); at a signalised junction the ego's light is red and the flow's
green for 5 s, then both green and every other red (the TrafficLightManipulator of the class).
The scenario ends 10 m after the ego has left the junction (``WaitEndIntersection`` →
``DriveDistance``), or by its 240 s timeout; its cars are removed and the lights given back.

Not simulated: ``stop_entries`` at junctions without lights (the background's drivers on the
other entries keep their own rules).
"""

from __future__ import annotations

from typing import ClassVar

from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE
from pcsg_bench.envs.scenarios.actor_flow import ActorFlow
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.lane_obstacle import SCENARIO_TIMEOUT

__all__ = ["JunctionTurn", "left_of"]

FLOW_SPEED = 20.0  # [m/s] ``flow_speed`` default
SOURCE_DIST_INTERVAL = (25.0, 50.0)  # [m] ``source_dist_interval`` default
GREEN_LIGHT_DELAY = 5.0  # [s] the ego's red while the flow already has green
END_DISTANCE = 10.0  # [m] the ego drives this far after the junction


class JunctionTurn(Scenario):
    """A turn of the ego across a flow of traffic at the next junction."""

    fields = ("at", "flow_speed", "source_dist_interval")
    required = ("at",)
    timeout = SCENARIO_TIMEOUT
    #: The ego's movement there ("left" or "right").
    turn: ClassVar[str] = ""
    #: Whether the junction has lights (the Signalized classes) or not.
    signalized: ClassVar[bool] = True
    #: The flow starts this many times ``flow_speed`` metres before the junction [s].
    source_factor: ClassVar[float] = 4.0
    #: ... and ends this many times ``flow_speed`` metres past it [s].
    sink_factor: ClassVar[float] = 2.5
    #: Whether the way starts filled with the flow's cars.
    initial_actors: ClassVar[bool] = False

    def flow_arm(self, arm: str) -> str:
        """The arm the flow comes from, for an ego arriving from ``arm``."""
        raise NotImplementedError

    def plan(self) -> None:
        spec = self.spec
        speed = spec.get("flow_speed", FLOW_SPEED)
        interval = spec.get("source_dist_interval", SOURCE_DIST_INTERVAL)
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or speed <= 0:
            raise ValueError(f"{self.name}: 'flow_speed' must be a number > 0, got {speed!r}")
        if (
            not isinstance(interval, (list, tuple))
            or len(interval) != 2
            or not 0 < interval[0] <= interval[1]
        ):
            raise ValueError(
                f"{self.name}: 'source_dist_interval' must be [min, max] > 0, got {interval!r}"
            )
        self.flow_speed, self.interval = float(speed), (float(interval[0]), float(interval[1]))
        route, town = self.route, self.town
        spans = route.junction_spans()
        k = self.next_junction()
        self.junction, self.arm, conn = route.junctions[k]
        junction = town.junctions[self.junction]
        info = town.lane_info
        if (junction.control == "signal") != self.signalized:
            kind = "signalised" if self.signalized else "unsignalised"
            raise ScenarioSetupError(f"{self.name} needs a {kind} junction ahead")
        if info[conn].movement != self.turn:
            raise ScenarioSetupError(f"{self.name}: the route does not turn {self.turn} there")
        self.source_arm = self.flow_arm(self.arm)
        flows = self._flow_connectors(conn)
        if not flows:
            raise ScenarioSetupError(f"{self.name}: no straight traffic from {self.source_arm}")
        self.flow_conn = flows[0]
        self.entry = info[self.flow_conn].predecessors[0]
        self.exit = info[self.flow_conn].successors[0]
        length = float(town.table.length[self.entry])
        self.source_s = max(0.0, length - self.source_factor * self.flow_speed)
        self.sink_s = min(float(town.table.length[self.exit]), self.sink_factor * self.flow_speed)
        self.junction_start = float(route.dense_s[spans[k][0]])
        self.junction_end = float(route.dense_s[spans[k][1]])

    def _flow_connectors(self, conn: int) -> list[int]:
        """The straight connectors from the flow's arm that meet the ego's path, the rightmost
        entry lane first."""
        town = self.town
        info = town.lane_info
        junction = town.junctions[self.junction]
        meets = {z.other for z in junction.conflicts.get(conn, ()) if z.kind != "diverge"}
        out = [
            c
            for c in junction.connectors
            if info[c].from_arm == self.source_arm and info[c].movement == "straight" and c in meets
        ]
        # The rightmost lane: the one whose entry has no lane to its right.
        return sorted(out, key=lambda c: (info[info[c].predecessors[0]].right is not None, c))

    def describe(self) -> dict:
        return {**super().describe(), "flow_speed": self.flow_speed}

    # ---------------------------------------------------------------- life cycle
    def start(self, progress) -> None:
        world = self.world
        junction = self.town.junctions[self.junction]
        lanes = frozenset([*junction.connectors, self.entry, self.exit])
        self.clear_route(progress.s, self.junction_end, lanes)
        self.flow = ActorFlow(
            world,
            self.entry,
            self.source_s,
            self.flow_conn,
            self.exit,
            self.sink_s,
            self.flow_speed,
            self.interval,
            self.initial_actors,
            self.actors,
        )
        self.left_at: float | None = None  # the ego's odometer when it left the junction
        self.ego_green = False
        if self.signalized:
            self._lights(ego_green=False)

    def _lights(self, ego_green: bool) -> None:
        green = (self.source_arm, self.arm) if ego_green else (self.source_arm,)
        self.freeze_lights(self.junction, green)

    def update(self, progress) -> None:
        world = self.world
        self.flow.step()
        late = world.time - self.triggered_at >= GREEN_LIGHT_DELAY
        if self.signalized and late and not self.ego_green:
            self._lights(ego_green=True)
            self.ego_green = True
        if self.left_at is None and progress.s > self.junction_end:
            self.left_at = world.ego.odometer
        if self.left_at is not None and world.ego.odometer - self.left_at > END_DISTANCE:
            self._end()

    def _end(self) -> None:
        self.remove_actors()
        if self.signalized:
            self.world.signals.release(self.junction, self.world.time)
        self.done = True

    def time_out(self) -> dict:
        if self.signalized:
            self.world.signals.release(self.junction, self.world.time)
        return super().time_out()


def left_of(arm: str) -> str:
    """The arm on the left of a driver arriving from ``arm``."""
    return OPPOSITE[CCW_NEXT[arm]]
