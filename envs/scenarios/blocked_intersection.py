"""``BlockedIntersection``: a car stands just after the junction ahead, in the ego's way out
(leaderboard 2.0).

scenario_runner ``blocked_intersection.py``: at the trigger a car appears on the route 5 m past
the first route point after the junction (``generate_target_waypoint_in_route(...).next(5)``),
standing with its brakes on, and the junction and the ego's entry are cleared of background
vehicles (``HandleJunctionScenario(clear_junction, clear_ego_entry)``). Once the ego is within
13 m of it (``InTriggerDistanceToVehicle``) it stays 10 s more, then it is removed; the scenario
also ends by its 240 s timeout. The ego must stop behind it, in or before the junction, and
wait.

Not simulated: ``stop_entries`` (LB2.0's background stops on the junction's other entries while
the ego waits in it); here those drivers keep their own junction rules.
"""

from __future__ import annotations

import math

from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import route_pose
from pcsg_bench.envs.scenarios.lane_obstacle import SCENARIO_TIMEOUT
from pcsg_bench.envs.scenarios.parked_obstacle import BROKEN_DOWN_CAR

__all__ = ["BLOCKER_DISTANCE", "BlockedIntersection"]

BLOCKER_DISTANCE = 5.0  # [m] past the junction's exit (``_blocker_distance``)
TRIGGER_DISTANCE = 13.0  # [m] the ego this close to the blocker... (``_trigger_distance``)
STOP_TIME = 10.0  # [s] ... and it stays this much longer (``_stop_time``)


class BlockedIntersection(Scenario):
    """A car blocking the exit of the next junction (LB2.0's ``BlockedIntersection``)."""

    name = "BlockedIntersection"
    fields = ("at",)
    timeout = SCENARIO_TIMEOUT

    def plan(self) -> None:
        route = self.route
        k = self.next_junction()
        self.connectors = frozenset(self.town.junctions[route.junctions[k][0]].connectors)
        span = route.junction_spans()[k]
        if span[1] + 1 >= len(route.dense):
            raise ScenarioSetupError(f"BlockedIntersection at {self.at} m: no road after it")
        self.junction_s = (float(route.dense_s[span[0]]), float(route.dense_s[span[1]]))
        self.junction_start = self.junction_s[0]
        self.blocker_s = float(route.dense_s[span[1] + 1]) + BLOCKER_DISTANCE
        if self.blocker_s + 0.5 * BROKEN_DOWN_CAR.length > float(route.dense_s[-1]):
            raise ScenarioSetupError(f"BlockedIntersection at {self.at} m: no road after it")

    def start(self, progress) -> None:
        """The blocker appears; the junction and the ego's way to it are cleared."""
        world, route = self.world, self.route
        x, y, h, _i = route_pose(route, self.blocker_s)
        self.blocker = world.add_obstacle(x, y, h, *BROKEN_DOWN_CAR, "blocking_car")
        self.actors = [self.blocker]
        self.close_since: float | None = None
        self.clear_route(progress.s, self.junction_s[1], self.connectors)

    def update(self, progress) -> None:
        world = self.world
        ego, b = world.ego, self.blocker
        if self.close_since is None:
            d = math.hypot(ego.position[0] - b.position[0], ego.position[1] - b.position[1])
            if d < TRIGGER_DISTANCE:
                self.close_since = world.time
        elif world.time - self.close_since >= STOP_TIME:
            self.remove_actors()
            self.done = True
