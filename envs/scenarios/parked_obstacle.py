"""``ParkedObstacle``: a broken-down car with two cones behind it closes the route's lane.

Benchmark v2's ``S1``, kept for leaderboard-2.0-style suites (LB2.0's ``ParkedObstacle`` /
``Accident`` family: the ego must change lane round it). It is not an LB1.0 scenario: LB1.0's
``Scenario1`` is :class:`~pcsg_bench.envs.scenarios.control_loss.ControlLoss`. Placed at reset
``at`` route metres on a multi-lane road; the way round is the neighbour lane.
"""

from __future__ import annotations

from pcsg_bench.envs.actors.base import Dimensions
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import offset, route_pose

__all__ = ["BROKEN_DOWN_CAR", "CONE", "ParkedObstacle", "place_broken_down_car"]

BROKEN_DOWN_CAR = Dimensions(4.6, 1.9, 1.5)
CONE = Dimensions(0.4, 0.4, 0.7)
CONE_PLACES = ((4.5, 0.8), (6.5, -0.8))  # (behind the car's centre, left of it) of each cone


class ParkedObstacle(Scenario):
    """A broken-down car and cones blocking the route's lane (v2's ``S1``)."""

    name = "ParkedObstacle"
    fields = ("at",)

    def plan(self) -> None:
        _x, _y, _h, i = route_pose(self.route, self.at)
        info = self.town.lane_info[int(self.route.dense_lane[i])]
        if info.kind != "road" or (info.left is None and info.right is None):
            raise ScenarioSetupError(
                f"ParkedObstacle at {self.at} m is not on a multi-lane road (no way round)"
            )

    def setup(self, world) -> None:
        super().setup(world)
        x, y, h, _i = route_pose(self.route, self.at)
        self.actors = list(place_broken_down_car(world, x, y, h))

    def reached(self, progress) -> bool:
        return True  # nothing happens later: the obstacles stand there from the start


def place_broken_down_car(world, x: float, y: float, heading: float) -> tuple:
    """A broken-down car centred at ``(x, y)`` and two cones behind it (static obstacles)."""
    car = world.add_obstacle(x, y, heading, *BROKEN_DOWN_CAR, "broken_down_car")
    cones = []
    for back, lat in CONE_PLACES:
        cx, cy = offset(x, y, heading, lat, -back)
        cones.append(world.add_obstacle(cx, cy, heading, *CONE, "cone"))
    return (car, *cones)
