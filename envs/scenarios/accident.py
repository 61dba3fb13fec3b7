"""``Accident``: a police car and two crashed cars close the route's lane (leaderboard 2.0).

scenario_runner ``route_obstacles.py`` ``Accident``: a police car ``distance`` metres (default 120)
after the trigger, the two cars of the accident 10 m and 16 m beyond it, all displaced
``0.6 × lane_width / 2`` towards ``direction`` (default right), standing; a warning sign at the
trigger; the ego must change lane round them. Its life cycle (timeout, end, clearing the lane)
is :mod:`~pcsg_bench.envs.scenarios.lane_obstacle`'s.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.lane_obstacle import LaneObstacle, Prop
from pcsg_bench.envs.scenarios.parked_obstacle import BROKEN_DOWN_CAR

__all__ = ["ACCIDENT_DISTANCES", "Accident"]

ACCIDENT_OFFSET = 0.6  # × lane_width / 2 towards ``direction`` (``_offset``)
#: Where the police car and the two crashed cars stand after the obstacle point
#: (``_first_distance`` 10 m, then ``_second_distance`` 6 m) [m].
ACCIDENT_DISTANCES = (("police_car", 0.0), ("crashed_car", 10.0), ("crashed_car", 16.0))


class Accident(LaneObstacle):
    """A police car and two crashed cars in the route's lane (LB2.0's ``Accident``)."""

    name = "Accident"
    default_distance = 120.0
    warning_label = "warning_accident"

    def props(self, lane_width: float) -> list[Prop]:
        toward = ACCIDENT_OFFSET * lane_width / 2
        return [Prop(ahead, toward, BROKEN_DOWN_CAR, label) for label, ahead in ACCIDENT_DISTANCES]
