"""Something stands in the route's lane ahead and the ego must change lane round it: what
leaderboard 2.0's :class:`~.accident.Accident`, :class:`~.construction_obstacle.ConstructionObstacle`
and :class:`~.parked_obstacle.ParkedObstacle` share (scenario_runner ``route_obstacles.py``,
``construction_crash_vehicle.py``).

Geometry, as scenario_runner builds it: from the trigger (``at`` route metres) the props stand
``distance`` metres further along the lane (each class's default; a walk along the lane stops at
the next junction, as ``_move_waypoint_forward`` does), on the lane, displaced towards
``direction`` (``right``: the ego passes on the lane to its left); a warning sign marks the
trigger beyond the kerb-side edge of the road (with ``direction`` right). The scenario ends when the ego is ``END_DISTANCE``
(50 m) past the props (``WaitUntilInFrontPosition``), or when its timeout of 240 s from the
trigger runs out (``ScenarioTimeout``, :attr:`~.base.Scenario.timeout`); either way its props are
removed (``ActorDestroy``). At the trigger the background vehicles in the route lane between the
ego and the props are removed (``LeaveSpaceInFront`` / ``RemoveRoadLane``), so the ego meets the
obstacle itself, not a queue behind it.

Only the variants whose way round is a lane of the ego's own direction are simulated: the
``…TwoWays`` variants (round through the oncoming lane) are not, and a definition on a road
without a lane on the passing side cannot be built (:class:`~.base.ScenarioSetupError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pcsg_bench.envs.actors.base import Dimensions
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import offset, route_pose

__all__ = ["DIRECTIONS", "END_DISTANCE", "WARNING_SIGN", "LaneObstacle", "Prop"]

DIRECTIONS = ("right", "left")
END_DISTANCE = 50.0  # [m] the scenario ends this far past its props (``_end_distance``)
SCENARIO_TIMEOUT = 240.0  # [s] ``_scenario_timeout`` of every route-blocking class
SPACE_MARGIN = 20.0  # [m] ``LeaveSpaceInFront(distance + 20)``: the cleared lane ends this far past
#: ``static.prop.warningaccident`` / ``warningconstruction``: an A-frame sign (size assumed).
WARNING_SIGN = Dimensions(0.9, 0.4, 1.1)
SIGN_BEYOND_EDGE = 0.3  # [m] the warning sign stands this far beyond the road's edge


@dataclass(frozen=True)
class Prop:
    """One prop of the obstacle, relative to the obstacle point.

    Attributes:
        ahead: Along the lane, ahead of the obstacle point [m].
        toward: Towards ``direction`` from the lane centre [m] (negative: the other way).
        dims: Its size.
        label: Its label (what the sensors and the events call it).
        flat: Flat debris that everyone drives over (the sensors draw it, nothing collides).
    """

    ahead: float
    toward: float
    dims: Dimensions
    label: str
    flat: bool = False


class LaneObstacle(Scenario):
    """Props in the route's lane ``distance`` metres after the trigger; pass them or time out."""

    fields = ("at", "distance", "direction")
    required = ("at",)
    timeout = SCENARIO_TIMEOUT
    #: The class's default ``distance`` from the trigger to the obstacle point [m].
    default_distance: ClassVar[float] = 100.0
    #: Label of its warning sign at the trigger.
    warning_label: ClassVar[str] = "warning_sign"

    def props(self, lane_width: float) -> list[Prop]:
        """The props, relative to the obstacle point (each class's layout)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ geometry
    def plan(self) -> None:
        spec = self.spec
        direction = spec.get("direction", "right")
        if direction not in DIRECTIONS:
            raise ValueError(
                f"{self.name}: 'direction' must be one of {DIRECTIONS}, got {direction!r}"
            )
        distance = spec.get("distance", self.default_distance)
        if isinstance(distance, bool) or not isinstance(distance, (int, float)) or distance < 0:
            raise ValueError(f"{self.name}: 'distance' must be a number >= 0, got {distance!r}")
        self.direction = direction
        self.sign = -1.0 if direction == "right" else 1.0  # "towards direction" as a left offset
        route = self.route
        _x, _y, _h, i0 = route_pose(route, self.at)
        lane = int(route.dense_lane[i0])
        info = self.town.lane_info[lane]
        passing = info.left if direction == "right" else info.right
        if info.kind != "road" or passing is None:
            raise ScenarioSetupError(
                f"{self.name} at {self.at} m: no lane on the {_other(direction)} of the route's "
                "lane to pass it by (the TwoWays variants are not simulated)"
            )
        self.lane_width = float(self.town.table.width[lane])
        layout = self.props(self.lane_width)
        length = max(p.ahead for p in layout) - min(p.ahead for p in layout)
        limit = self._junction_ahead(i0) - max(p.ahead for p in layout)
        self.obstacle_s = min(self.at + float(distance), limit)
        if (
            self.obstacle_s < self.at
            or int(route.dense_lane[route_pose(route, self.obstacle_s)[3]]) != lane
        ):
            raise ScenarioSetupError(
                f"{self.name} at {self.at} m: no {length:.0f} m of the route's lane ahead "
                "before the next junction or lane change"
            )
        self.first_s = self.obstacle_s + min(p.ahead for p in layout)
        last = self.obstacle_s + max(p.ahead for p in layout)
        self.end_s = min(last + END_DISTANCE, self._junction_ahead(i0))
        self.last_s = last

    def _junction_ahead(self, i0: int) -> float:
        """Route metres of the next junction entry after dense index ``i0`` (the route's end)."""
        route = self.route
        for first, _last in route.junction_spans():
            if first > i0:
                return float(route.dense_s[first])
        return float(route.dense_s[-1])

    # ---------------------------------------------------------------- life cycle
    def setup(self, world) -> None:
        super().setup(world)
        route = self.route
        x, y, h, _i = route_pose(route, self.obstacle_s)
        actors = []
        for p in self.props(self.lane_width):
            px, py = offset(x, y, h, self.sign * p.toward, p.ahead)
            dims = p.dims
            if p.flat:
                actors.append(world.add_flat_prop(px, py, h, dims.length, dims.width, dims.height))
            else:
                actors.append(world.add_obstacle(px, py, h, *dims, p.label))
        if self.direction == "right":
            actors.append(self._warning_sign(world))
        self.actors = actors

    def _warning_sign(self, world):
        """The warning sign at the trigger, just beyond the kerb-side edge of the road.

        Only with ``direction`` right: scenario_runner walks ``get_left_lane`` for ``left``,
        which crosses the oncoming lanes to the far kerb; here no sign is placed then.
        """
        x, y, h, i = route_pose(self.route, self.at)
        lane = int(self.route.dense_lane[i])
        info = self.town.lane_info
        edge = 0.5 * self.lane_width
        step = info[lane].right
        while step is not None and info[step].kind == "road":
            edge += float(self.town.table.width[step])
            step = info[step].right
        sx, sy = offset(x, y, h, -(edge + SIGN_BEYOND_EDGE + 0.5 * WARNING_SIGN.width))
        return world.add_obstacle(sx, sy, h + 0.5 * np.pi, *WARNING_SIGN, self.warning_label)

    def start(self, progress) -> None:
        """Clear the route lane between the ego and the props of background vehicles."""
        self.clear_route(progress.s, self.last_s + SPACE_MARGIN)

    def update(self, progress) -> None:
        """Ends once the ego is :data:`END_DISTANCE` past the props (its props are removed)."""
        if progress.s > self.end_s:
            self.remove_actors()
            self.done = True

    def describe(self) -> dict:
        return {
            **super().describe(),
            "obstacle_m": round(self.obstacle_s, 1),
            "direction": self.direction,
        }


def _other(direction: str) -> str:
    return "left" if direction == "right" else "right"
