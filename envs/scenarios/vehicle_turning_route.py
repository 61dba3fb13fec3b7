"""``VehicleTurningRoute`` (LB1.0 ``Scenario4``): a cyclist crosses the road the ego turns into.

scenario_runner ``srunner/scenarios/object_crash_intersection.py`` (transfuser ``cvpr2021``),
class ``VehicleTurningRoute``:

* From the trigger, follow the ego's route into its next junction and out of it
  (``generate_target_waypoint_in_route``); 8 m further along that lane (``start_distance``),
  step to the rightmost lane (``get_right_driving_lane``: every step counts in ``n``, a parking
  lane too, and the sidewalk's step as well: ``n`` is 1 on a rightmost lane with the sidewalk
  beside it).
* The ``vehicle.diamondback.century`` stands ``n`` m further along (``added_dist``), one lane
  width to the right, facing across the road (yaw + 270°); a spawn into something moves it 0.5 m
  further, up to 6 attempts. It is hidden underground until the scenario triggers.
* It is released when the ego is within ``13 + dist_to_travel`` m of it along the route (and not
  past it), ``dist_to_travel = lane_width + 1.10 * lane_width * n`` (``lane_width`` of the
  trigger's lane), and rides ``KeepVelocity`` at 10 m/s over ``0.3`` then ``0.7`` of
  ``dist_to_travel``; then its throttle is released, and 5 s later (``TimeOut(5)``) it is removed.

``KeepVelocity`` applies full throttle until 10 m/s: CARLA's bicycle physics is not in the
sources, so the cyclist accelerates at :data:`CYCLIST_ACCELERATION` and coasts at
:data:`COAST_DECELERATION` (assumed). It is a cyclist: hitting it is a vehicle collision (LB1.0).
"""

from __future__ import annotations

import math

from pcsg_bench.envs.actors.base import CYCLIST_DIMENSIONS, ActorKind
from pcsg_bench.envs.actors.contacts import Footprint
from pcsg_bench.envs.road.routes import RouteOption
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import (
    JUNCTION_OPTIONS,
    along_lane,
    blocked,
    lane_point,
    next_turn,
    right_of,
    route_distance,
    route_pose,
)

__all__ = ["COAST_DECELERATION", "CYCLIST_ACCELERATION", "VehicleTurningRoute"]

AFTER_JUNCTION = 8.0  # [m] ``start_distance`` past the junction's exit
SPAWN_RETRY_STEP = 0.5  # [m] added per failed spawn...
SPAWN_ATTEMPTS = 6  # ... this many times
TRIGGER_BASE = 13.0  # [m] ``bycicle_start_dist = 13 + dist_to_travel``
TRAVEL_FACTOR = 1.10  # ``dist_to_travel = lane_width + 1.10 * lane_width * n``
TARGET_SPEED = 10.0  # [m/s] ``_other_actor_target_velocity``
COAST_TIME = 5.0  # [s] ``TimeOut(5)`` after the crossing, then ``ActorDestroy``
CYCLIST_ACCELERATION = 3.5  # [m/s2] full throttle from standstill (assumed)
COAST_DECELERATION = 0.5  # [m/s2] rolling without throttle (assumed)


class VehicleTurningRoute(Scenario):
    """A cyclist crossing the exit road of the ego's turn (LB1.0 ``Scenario4``)."""

    name = "VehicleTurningRoute"
    ids = ("Scenario4",)

    @classmethod
    def subtype_at(cls, route, at: float, name: str) -> str:
        turn = next_turn(route, at)
        return {RouteOption.LEFT: "S4left", RouteOption.RIGHT: "S4right"}.get(turn, "none")

    def plan(self) -> None:
        if self.subtype() == "none":
            raise ScenarioSetupError("VehicleTurningRoute needs a left or right turn ahead")
        town, route = self.town, self.route
        ref = self.reference()
        exit_i = self._junction_exit(ref.x, ref.y)
        x, y, _h, _i = route_pose(route, float(route.dense_s[exit_i]))
        exit_point = lane_point(town, route, x, y, float(route.dense_s[exit_i]))
        outer = along_lane(town, exit_point, AFTER_JUNCTION, stop_at_junction=False)
        n = 0  # get_right_driving_lane: every step right counts, the sidewalk's too
        while True:
            n += 1
            nxt = right_of(town, outer)
            if nxt is None:
                break
            outer = nxt
        added = float(n)
        length, width, _height = CYCLIST_DIMENSIONS
        for _attempt in range(SPAWN_ATTEMPTS):
            base = along_lane(town, outer, added, stop_at_junction=False)
            cx, cy = base.shifted(outer.width)
            yaw = base.heading + math.pi / 2
            if not blocked(town, Footprint(cx, cy, yaw, 0.5 * length, 0.5 * width), self.others):
                break
            added += SPAWN_RETRY_STEP
        else:
            raise ScenarioSetupError(
                f"VehicleTurningRoute: no room for the cyclist after {SPAWN_ATTEMPTS} attempts"
            )
        self.n = n
        self.pose = (cx, cy, yaw)
        self.travel = ref.width + TRAVEL_FACTOR * ref.width * n
        self.release_distance = TRIGGER_BASE + self.travel
        self.cyclist_s = route_distance(route, cx, cy, near=float(route.dense_s[exit_i]))

    def _junction_exit(self, x: float, y: float) -> int:
        """Dense index of the route's first point out of the junction after the trigger."""
        route = self.route
        d2 = (route.dense[:, 0] - x) ** 2 + (route.dense[:, 1] - y) ** 2
        i = len(d2) - 1 - int(d2[::-1].argmin())  # CARLA keeps the last of equals
        opts = route.dense_option
        reached = False
        for k in range(i + 1, len(opts)):
            inside = int(opts[k]) in JUNCTION_OPTIONS
            reached = reached or inside
            if reached and not inside:
                return k
        raise ScenarioSetupError("VehicleTurningRoute: the route ends before leaving a junction")

    def describe(self) -> dict:
        return {**super().describe(), "release_distance": round(self.release_distance, 2)}

    def start(self, progress) -> None:
        """The cyclist appears at the curb (hidden underground until now), hand brake on."""
        world = self.world
        cx, cy, yaw = self.pose
        reach = self.travel + TARGET_SPEED * COAST_TIME
        end = (cx + reach * math.cos(yaw), cy + reach * math.sin(yaw))
        bike = world.pedestrians.spawn_scripted((cx, cy), end, 0.0)
        bike.kind = ActorKind.CYCLIST
        bike.LENGTH, bike.WIDTH, bike.height = CYCLIST_DIMENSIONS
        bike.diagonal = math.hypot(CYCLIST_DIMENSIONS.length, CYCLIST_DIMENSIONS.width)
        bike.heading = yaw
        self.bike = bike
        self.actors = [bike]
        self.phase = "waiting"
        self.coast_since = 0.0

    def update(self, progress) -> None:
        world, bike = self.world, self.bike
        dt = world.dt
        if bike.down_until > 0:  # knocked down: removed with the knock-down
            self.done = True
            return
        if self.phase == "waiting":
            if self.cyclist_s - self.release_distance < progress.s < self.cyclist_s:
                self.phase = "riding"
            else:
                return
        if self.phase == "riding":
            bike.speed = min(TARGET_SPEED, bike.speed + CYCLIST_ACCELERATION * dt)
            if bike.d >= self.travel:
                self.phase = "coasting"
                self.coast_since = world.time
            return
        bike.speed = max(0.0, bike.speed - COAST_DECELERATION * dt)
        if world.time - self.coast_since >= COAST_TIME - 1e-9:
            if bike in world.pedestrians.peds:
                world.pedestrians.remove(bike)
            self.done = True
