"""``DynamicObjectCrossing`` (LB1.0 ``Scenario3``): a walker steps out from behind a vending
machine at the right curb and crosses the road in front of the ego.

scenario_runner ``srunner/scenarios/object_crash_vehicle.py`` (transfuser ``cvpr2021``), class
``DynamicObjectCrossing`` with ``adversary_type=False`` (a walker), as the leaderboard builds it:

* From the trigger's waypoint, step to the right lane by lane until the sidewalk: every step
  counts in ``_num_lane_changes`` (``n``, from 1), and every lane (a parking lane too) passed adds
  1.5 m to ``_start_distance`` (from 12 m).
* The walker stands ``_start_distance`` along the last lane (stopping at a junction's entry),
  one lane width (``offset k = 1.0``) to its right, facing across the road (yaw + 270°).
  Spawning into something moves it 0.4 m further, up to 20 attempts; then the scenario is not
  built.
* The ``static.prop.vendingmachine`` blocker stands at 0.9 of the way from the trigger's waypoint
  to the walker (``shift = 0.9``), turned to face the road.
* Both are spawned, then hidden underground until the scenario triggers; they appear then.
* The walker is released when the ego is within ``12 + n`` m of it along the route (and not
  past it: ``InTriggerDistanceToLocationAlongRoute``), walks at ``3 + 0.4 n`` m/s for half of
  ``lane_width + 1.25 * lane_width * n`` (``lane_width`` of the trigger's lane), then on for up to
  that whole width more, until the ego has driven 5 m (``ego_pass_machine``); then it stops and
  both are removed (``ActorDestroy``).
"""

from __future__ import annotations

import math

from pcsg_bench.envs.actors.contacts import Footprint
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import along_lane, blocked, right_of, route_distance

__all__ = ["BLOCKER_SIZE", "DynamicObjectCrossing"]

START_DISTANCE = 12.0  # [m] ``_start_distance`` before the lanes to the right
LANE_STEP_DISTANCE = 1.5  # [m] added per lane passed on the way to the sidewalk
SPAWN_RETRY_STEP = 0.4  # [m] added to the start distance per failed spawn...
SPAWN_ATTEMPTS = 20  # ... this many times (``_number_of_attempts``)
WALKER_OFFSET = 1.0  # lane widths to the right of the last lane (``offset['k']``)
BLOCKER_SHIFT = 0.9  # the blocker's fraction of the way from the trigger to the walker
TRIGGER_BASE = 12.0  # [m] ``dist_to_trigger = 12 + n``
SPEED_BASE = 3.0  # [m/s] walker speed ``3 + 0.4 n``...
SPEED_PER_LANE = 0.4
CROSS_FACTOR = 1.25  # ``lane_width + 1.25 * lane_width * n``
EGO_PASS_DISTANCE = 5.0  # [m] ``ego_pass_machine``: the ego drives this far, the walker stops
#: ``static.prop.vendingmachine``: length (facing the road), width, height [m]. Its extent is
#: not in the sources; a vending machine's size is assumed.
BLOCKER_SIZE = (0.9, 1.1, 2.0)
WALKER_SIZE = 0.5  # [m] a walker's footprint side (as the town's pedestrians)


class DynamicObjectCrossing(Scenario):
    """An occluded walker crossing ahead of the ego (LB1.0 ``Scenario3``)."""

    name = "DynamicObjectCrossing"
    ids = ("Scenario3",)

    def plan(self) -> None:
        town = self.town
        ref = self.reference()
        n, start, outer = 1, START_DISTANCE, ref  # outer: the last lane stepped onto
        while True:
            nxt = right_of(town, outer)
            n += 1
            if nxt is None:
                break
            start += LANE_STEP_DISTANCE
            outer = nxt
        stop_at_junction = town.lane_info[ref.lane].kind != "connector"  # "patches false junctions"
        others = self.others
        for _attempt in range(SPAWN_ATTEMPTS):
            base = along_lane(town, outer, start, stop_at_junction)
            wx, wy = base.shifted(WALKER_OFFSET * outer.width)
            yaw = base.heading + math.pi / 2  # facing across the road, to the left
            bx = ref.x + BLOCKER_SHIFT * (wx - ref.x)
            by = ref.y + BLOCKER_SHIFT * (wy - ref.y)
            walker = Footprint(wx, wy, yaw, 0.5 * WALKER_SIZE, 0.5 * WALKER_SIZE)
            box = Footprint(bx, by, yaw + math.pi, 0.5 * BLOCKER_SIZE[0], 0.5 * BLOCKER_SIZE[1])
            if not blocked(town, walker, others) and not blocked(town, box, others):
                break
            start += SPAWN_RETRY_STEP
        else:
            raise ScenarioSetupError(
                f"DynamicObjectCrossing: no room for the walker and its blocker after "
                f"{SPAWN_ATTEMPTS} attempts"
            )
        self.n = n
        self.walker_pose = (wx, wy, yaw)
        self.blocker_pose = (bx, by, yaw + math.pi)
        self.speed = SPEED_BASE + SPEED_PER_LANE * n
        self.cross = ref.width + CROSS_FACTOR * ref.width * n
        self.release_distance = TRIGGER_BASE + n
        self.walker_s = route_distance(self.route, wx, wy, near=self.at + start)

    def describe(self) -> dict:
        return {
            **super().describe(),
            "walker_speed": round(self.speed, 2),
            "release_distance": round(self.release_distance, 2),
        }

    def start(self, progress) -> None:
        """The walker and the blocker appear (they were hidden underground until now)."""
        world = self.world
        bx, by, byaw = self.blocker_pose
        length, width, height = BLOCKER_SIZE
        self.blocker = world.add_obstacle(bx, by, byaw, length, width, height, "vending_machine")
        wx, wy, yaw = self.walker_pose
        end = (wx + 1.5 * self.cross * math.cos(yaw), wy + 1.5 * self.cross * math.sin(yaw))
        self.walker = world.pedestrians.spawn_scripted((wx, wy), end, 0.0)  # hand brake on
        self.actors = [self.blocker, self.walker]
        self.phase = "waiting"
        self.odometer = 0.0

    def update(self, progress) -> None:
        world, walker = self.world, self.walker
        if walker.down_until > 0:  # knocked down: it is removed with the knock-down
            self._end(remove_walker=False)
            return
        if self.phase == "waiting":
            ego_s = progress.s
            if self.walker_s - self.release_distance < ego_s < self.walker_s:
                self.phase = "crossing"
                walker.speed = self.speed
            return
        walked = walker.d
        if self.phase == "crossing" and walked >= 0.5 * self.cross:
            self.phase = "clearing"
            self.odometer = world.ego.odometer
        if self.phase == "clearing" and (
            walked >= 1.5 * self.cross - 1e-9
            or world.ego.odometer - self.odometer > EGO_PASS_DISTANCE
        ):
            self._end(remove_walker=True)

    def _end(self, remove_walker: bool) -> None:
        world = self.world
        if remove_walker and self.walker in world.pedestrians.peds:
            world.pedestrians.remove(self.walker)
        if self.blocker in world.obstacles:
            world.remove_obstacle(self.blocker)
        self.done = True
