"""``ConstructionObstacle``: a construction site of cones, a warning board and debris closes the
route's lane (leaderboard 2.0).

scenario_runner ``construction_crash_vehicle.py`` ``ConstructionObstacle``, around the
construction point ``distance`` metres (default 100) after the trigger: a traffic warning board
5 m before it across the lane centre, dirt debris 2 m after it, and cones from a point
``0.85 × lane_width / 2`` on the far side from ``direction`` — 4 along the lane every 2 m, then 3
across it towards ``direction`` every 1 m — so the lane is closed and the way round is the lane
on the other side; a warning sign at the trigger. Its life cycle (timeout, end, clearing the
lane) is :mod:`~pcsg_bench.envs.scenarios.lane_obstacle`'s.
"""

from __future__ import annotations

from pcsg_bench.envs.actors.base import Dimensions
from pcsg_bench.envs.scenarios.control_loss import DEBRIS_SIZE
from pcsg_bench.envs.scenarios.lane_obstacle import LaneObstacle, Prop
from pcsg_bench.envs.scenarios.parked_obstacle import CONE

__all__ = ["ConstructionObstacle"]

#: ``static.prop.trafficwarning``: an arrow board across the lane (size assumed).
TRAFFIC_WARNING = Dimensions(0.6, 2.0, 2.2)
BOARD_BEFORE = 5.0  # [m] the board stands this far before the construction point
DEBRIS_AFTER = 2.0  # [m] the debris lies this far after it
CONE_EDGE = 0.85  # × lane_width / 2: the cones start this far on the far side from ``direction``
CONES_ALONG = (4, 2.0)  # cones along the lane, their spacing [m] (``_setup``)
CONES_ACROSS = (3, 1.0)  # cones across it at the far end, their spacing [m]


class ConstructionObstacle(LaneObstacle):
    """A construction site in the route's lane (LB2.0's ``ConstructionObstacle``)."""

    name = "ConstructionObstacle"
    default_distance = 100.0
    warning_label = "warning_construction"

    def props(self, lane_width: float) -> list[Prop]:
        edge = -CONE_EDGE * lane_width / 2
        n_along, d_along = CONES_ALONG
        n_across, d_across = CONES_ACROSS
        far = n_along * d_along
        props = [
            Prop(-BOARD_BEFORE, 0.0, TRAFFIC_WARNING, "traffic_warning"),
            Prop(DEBRIS_AFTER, 0.0, Dimensions(*DEBRIS_SIZE), "debris", flat=True),
        ]
        props += [Prop(k * d_along, edge, CONE, "cone") for k in range(1, n_along + 1)]
        props += [Prop(far, edge + k * d_across, CONE, "cone") for k in range(1, n_across + 1)]
        return props
