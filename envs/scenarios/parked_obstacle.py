"""``ParkedObstacle``: a car badly parked in the route's lane (leaderboard 2.0).

scenario_runner ``route_obstacles.py`` ``ParkedObstacle``: a car ``distance`` metres (default 120)
after the trigger, displaced ``0.7 × lane_width / 2`` towards ``direction`` (default right), a
warning sign at the trigger; the ego must change lane round it. Its life cycle (timeout, end,
clearing the lane) is :mod:`~pcsg_bench.envs.scenarios.lane_obstacle`'s.
"""

from __future__ import annotations

from pcsg_bench.envs.actors.base import Dimensions
from pcsg_bench.envs.scenarios.geometry import offset
from pcsg_bench.envs.scenarios.lane_obstacle import LaneObstacle, Prop

__all__ = ["BROKEN_DOWN_CAR", "CONE", "ParkedObstacle", "place_broken_down_car"]

#: A car of CARLA's ``base_type: car`` (size assumed: a mid-size sedan).
BROKEN_DOWN_CAR = Dimensions(4.6, 1.9, 1.5)
CONE = Dimensions(0.4, 0.4, 0.7)  # ``static.prop.constructioncone`` (size assumed)
PARKED_OFFSET = 0.7  # × lane_width / 2 towards ``direction`` (``_offset``)
CONE_PLACES = ((4.5, 0.8), (6.5, -0.8))  # place_broken_down_car: (behind the car, left of it)


class ParkedObstacle(LaneObstacle):
    """A parked car half in the route's lane (LB2.0's ``ParkedObstacle``)."""

    name = "ParkedObstacle"
    default_distance = 120.0
    warning_label = "warning_accident"

    def props(self, lane_width: float) -> list[Prop]:
        return [Prop(0.0, PARKED_OFFSET * lane_width / 2, BROKEN_DOWN_CAR, "parked_car")]


def place_broken_down_car(world, x: float, y: float, heading: float) -> tuple:
    """A broken-down car centred at ``(x, y)`` and two cones behind it (static obstacles): the
    lane-closing obstacle of the traffic tests and ``benchmarks/traffic_health.py``."""
    car = world.add_obstacle(x, y, heading, *BROKEN_DOWN_CAR, "broken_down_car")
    cones = []
    for back, lat in CONE_PLACES:
        cx, cy = offset(x, y, heading, lat, -back)
        cones.append(world.add_obstacle(cx, cy, heading, *CONE, "cone"))
    return (car, *cones)
