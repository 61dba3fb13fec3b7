"""``PedestrianCrossing``: three walkers cross the road just before the junction ahead, in front of
the ego (leaderboard 2.0).

scenario_runner ``pedestrian_crossing.py``: the collision point is the last route point before
the first junction after the trigger; the walkers stand on the sidewalk to its right, at (ahead,
out from the road) = (0.4, 1.5), (1.0, 2.5) and (1.6, 0.5) m, facing the road, hidden until the
ego arrives. When the ego is less than 3.5 s (``InTimeToArrivalToLocation``) or 12 m from the
collision point, each waits ``U(0, 1.5)`` s, then walks straight across at ``U(1.3, 2.0)`` m/s
for 2.3 times its distance to the collision point and disappears. The scenario ends when the
walkers are gone and the ego has driven 40 m since they set off (LB2.0's behaviour tree, as
written, never reports its end; its walkers are gone all the same). Before they appear, the
background vehicles in the ego's lane up to the junction are removed (``HandleJunctionScenario``
with ``clear_ego_entry``).

Difference: Town12's sidewalks are wider than ours (3 m), so the "out from the road" offsets are
measured from the kerb here, not from the sidewalk's centre.
"""

from __future__ import annotations

import math

from pcsg_bench.envs.scenarios.base import Scenario
from pcsg_bench.envs.scenarios.geometry import lane_point, right_of

__all__ = ["WALKER_PLACES", "PedestrianCrossing"]

#: (ahead of the collision point, out from the kerb) of each walker [m].
WALKER_PLACES = ((0.4, 1.5), (1.0, 2.5), (1.6, 0.5))
REACTION_TIME = 3.5  # [s] released when the ego is this close in time to the collision point
MIN_TRIGGER_DISTANCE = 12.0  # [m] ... or this close
WALK_FACTOR = 2.3  # each walks this many times its distance to the collision point
IDLE_MAX = 1.5  # [s] each waits U(0, IDLE_MAX) before it sets off
SPEED_RANGE = (1.3, 2.0)  # [m/s] each walks at U(*SPEED_RANGE)
EGO_END_DISTANCE = 40.0  # [m] the ego drives this far after the release


class PedestrianCrossing(Scenario):
    """A group of walkers crossing before the next junction (LB2.0's ``PedestrianCrossing``)."""

    name = "PedestrianCrossing"
    fields = ("at",)

    def plan(self) -> None:
        route, town = self.route, self.town
        entry = route.junction_spans()[self.next_junction()][0]
        k = entry - 1
        self.collision_s = float(route.dense_s[k])
        self.junction_start = float(route.dense_s[entry])
        cx, cy = route.dense[k]
        point = lane_point(town, route, float(cx), float(cy), self.collision_s)
        kerb = 0.5 * point.width  # from the route lane's centre to the kerb, lane by lane
        outer = point
        while (nxt := right_of(town, outer)) is not None:
            kerb += nxt.width
            outer = nxt
        self.collision = (float(cx), float(cy))
        h = point.heading
        self.places = []
        for ahead, out in WALKER_PLACES:
            x, y = point.shifted(kerb + out, ahead)
            self.places.append((x, y, h + math.pi / 2))  # facing across the road, to the left

    def start(self, progress) -> None:
        """The walkers appear on the sidewalk (hidden until now); the ego's lane is cleared."""
        world = self.world
        rng = world.rng
        self.walkers = []
        for x, y, yaw in self.places:
            walk = WALK_FACTOR * math.hypot(x - self.collision[0], y - self.collision[1])
            end = (x + walk * math.cos(yaw), y + walk * math.sin(yaw))
            p = world.pedestrians.spawn_scripted((x, y), end, 0.0)
            self.walkers.append(
                (p, float(rng.uniform(0.0, IDLE_MAX)), float(rng.uniform(*SPEED_RANGE)))
            )
        self.actors = [p for p, _idle, _speed in self.walkers]
        self.released_at: float | None = None
        self.released_odometer = 0.0
        self.clear_route(progress.s, self.collision_s)  # clear_ego_entry

    def update(self, progress) -> None:
        world = self.world
        ego = world.ego
        if self.released_at is None:
            if self.ego_arriving(self.collision, REACTION_TIME, MIN_TRIGGER_DISTANCE):
                self.released_at = world.time
                self.released_odometer = ego.odometer
            return
        for p, idle, speed in self.walkers:
            if p in world.pedestrians.peds:
                if p.down_until > 0:
                    continue  # knocked down: the pedestrians' manager removes it
                if not p.crossing and p.d > 0:
                    world.pedestrians.remove(p)  # it has walked its distance (ActorDestroy)
                elif world.time - self.released_at >= idle:
                    p.speed = speed
        walking = any(p in world.pedestrians.peds for p, _i, _s in self.walkers)
        if not walking and ego.odometer - self.released_odometer > EGO_END_DISTANCE:
            self.done = True
