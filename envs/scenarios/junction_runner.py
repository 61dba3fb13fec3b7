"""A crossing vehicle that ignores its light or its duty to give way, timed to meet the ego: what
leaderboard 2.0's :class:`~.opposite_vehicle_running_red_light.OppositeVehicleRunningRedLight`
and :class:`~.opposite_vehicle_taking_priority.OppositeVehicleTakingPriority` share
(scenario_runner ``opposite_vehicle_taking_priority.py``).

Geometry and timing, as scenario_runner builds them, at the first junction after the trigger
(``at`` route metres): the adversary waits on the entry from the ego's ``direction`` (default
right) whose straight movement crosses the ego's, 30 m before the junction (``_source_dist``, less
if its lane is shorter); the collision point is where the two movements meet. When the ego is
less than 2.2 s (``_sync_time``, ``InTimeToArrivalToLocation``) or 12 m (``_min_trigger_dist``)
from it, the adversary drives straight through at 60 km/h (``ConstantVelocityAgentBehavior``,
ignoring lights, signs and vehicles) for as long as the way to 10 m past its exit takes at that
speed, then it is removed; the scenario ends once the ego has left the junction
(``WaitEndIntersection``). At the trigger the junction, the ego's entry, the adversary's entry
and its exit are cleared of background vehicles (``HandleJunctionScenario``); the red-light
runner also freezes the junction's lights, the ego's green and every other red, until the end
(``TrafficLightFreezer``).

Not simulated: ``stop_entries`` of the priority violation (the background's drivers on the other
entries keep their own rules); the adversary is a car of the background's sizes, not an
emergency vehicle's.
"""

from __future__ import annotations

from typing import ClassVar

from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE, Conflict
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError

__all__ = ["DIRECTIONS", "JunctionRunner", "runner_candidates"]

DIRECTIONS = ("right", "left")
SOURCE_DISTANCE = 30.0  # [m] the adversary waits this far before the junction (``_source_dist``)
SINK_DISTANCE = 10.0  # [m] it drives to this far past its exit (``_sink_dist``)
ADVERSARY_SPEED = 60.0 / 3.6  # [m/s] ``_adversary_speed``
SYNC_TIME = 2.2  # [s] released when the ego is this close in time to the collision point...
MIN_TRIGGER_DISTANCE = 12.0  # [m] ... or this close (``_min_trigger_dist``)
# Background vehicles within these margins of the adversary's footprint are removed when it
# appears (solids never overlap).
CLEAR_LENGTH = 1.0
CLEAR_WIDTH = 0.5


class JunctionRunner(Scenario):
    """A rule-breaking crossing vehicle at the first junction after the trigger."""

    fields = ("at", "direction")
    required = ("at",)
    #: The junction control it needs: ``"signal"`` or ``"unsignalised"``.
    control: ClassVar[str] = ""
    #: Whether it freezes the junction's lights (the ego's green, the others red).
    freezes_lights: ClassVar[bool] = False

    def plan(self) -> None:
        direction = self.spec.get("direction", "right")
        if direction not in DIRECTIONS:
            raise ValueError(
                f"{self.name}: 'direction' must be one of {DIRECTIONS}, got {direction!r}"
            )
        self.direction = direction
        route, town = self.route, self.town
        spans = route.junction_spans()
        self.k = k = self.next_junction()
        junction = town.junctions[route.junctions[k][0]]
        if (junction.control == "signal") != (self.control == "signal"):
            raise ScenarioSetupError(
                f"{self.name} needs a {self.control} junction, the next one is {junction.control}"
            )
        candidates = runner_candidates(town, route, k, direction)
        if not candidates:
            raise ScenarioSetupError(
                f"{self.name}: no straight movement from the ego's {direction} crosses its path"
            )
        self.zone, self.runner_conn = candidates[0]
        info = town.lane_info
        self.entry = info[self.runner_conn].predecessors[0]
        self.exit = info[self.runner_conn].successors[0]
        length = float(town.table.length[self.entry])
        self.spawn_s = max(0.0, length - SOURCE_DISTANCE)
        ego_conn = route.junctions[k][2]
        s_mid = 0.5 * (self.zone.start + self.zone.end)
        cx, cy, _ch = town.table.pose(ego_conn, s_mid)
        self.collision = (float(cx), float(cy))
        self.junction_start = float(route.dense_s[spans[k][0]])
        self.junction_end = float(route.dense_s[spans[k][1]])
        # The way to 10 m past its exit, driven at 60 km/h: how long it drives before removal.
        way = (length - self.spawn_s) + float(town.table.length[self.runner_conn]) + SINK_DISTANCE
        self.drive_time = way / ADVERSARY_SPEED
        self.released_at: float | None = None  # when the adversary set off [s]

    def describe(self) -> dict:
        return {**super().describe(), "direction": self.direction, "junction": self.k}

    def subtype(self) -> str:
        return self.direction

    # ---------------------------------------------------------------- life cycle
    def start(self, progress) -> None:
        """The adversary appears standing on its entry; the junction is cleared (and frozen)."""
        world, town = self.world, self.town
        v = world.traffic.new_vehicle(
            self.entry,
            self.spawn_s,
            speed=0.0,
            desired_speed=ADVERSARY_SPEED,
            next_connector=self.runner_conn,
        )
        v.target_speed = 0.0  # standing until it is released
        self.adversary = v
        self.actors = [v]
        junction_id = self.route.junctions[self.k][0]
        junction = town.junctions[junction_id]
        lanes = frozenset([*junction.connectors, self.entry, self.exit])
        self.clear_route(progress.s, self.junction_end, lanes)
        self._clear_spawn_area(v)
        if self.freezes_lights:
            self.freeze_lights(junction_id, green=(self.route.junctions[self.k][1],))

    def update(self, progress) -> None:
        world = self.world
        if self.released_at is None:
            if self.ego_arriving(self.collision, SYNC_TIME, MIN_TRIGGER_DISTANCE):
                self.released_at = world.time
                v = self.adversary
                v.speed = v.target_speed = ADVERSARY_SPEED  # a constant-velocity agent
                v.ignores_rules = True
        elif world.time - self.released_at >= self.drive_time and self.actors:
            self.remove_actors()
            self.actors = []
        if self.released_at is not None and not self.actors and progress.s > self.junction_end:
            if self.freezes_lights:
                world.signals.release(self.route.junctions[self.k][0], world.time)
            self.done = True

    def _clear_spawn_area(self, runner) -> None:
        """Remove background vehicles the adversary would appear inside (solids never overlap)."""
        traffic = self.world.traffic
        area = footprint(runner)
        area = Footprint(
            area.x, area.y, area.yaw, area.half_length + CLEAR_LENGTH, area.half_width + CLEAR_WIDTH
        )
        for other in list(traffic.vehicles):
            if other is not runner and penetration(area, footprint(other)).depth > 0.0:
                traffic.remove_vehicle(other)


def runner_candidates(town, route, k: int, direction: str) -> list[tuple[Conflict, int]]:
    """Straight movements from the ego's ``direction`` side at junction ``k`` that cross its path.

    ``(conflict zone on the ego's connector, runner connector)`` in connector order (LB2.0 takes
    the first entry lane of that side).
    """
    info = town.lane_info
    _j, arm, conn = route.junctions[k]
    junction = town.junctions[route.junctions[k][0]]
    side = CCW_NEXT[arm] if direction == "right" else OPPOSITE[CCW_NEXT[arm]]
    out = []
    for c in sorted(junction.connectors):
        ci = info[c]
        if ci.from_arm != side or ci.movement != "straight":
            continue
        zone = next(
            (z for z in junction.conflicts.get(conn, ()) if z.other == c and z.kind != "diverge"),
            None,
        )
        if zone is not None:
            out.append((zone, c))
    return out
