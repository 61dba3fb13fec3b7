"""Where a scenario's actors go: lane points, walks along lanes, the lanes to the right, route
distances of locations.

These are scenario_runner's map queries, on our towns: ``map.get_waypoint(location)`` is
:func:`lane_point`, ``waypoint.next(d)`` and ``get_location_in_distance_from_wp`` are
:func:`along_lane`, ``waypoint.get_right_lane()`` is :func:`right_of`, and
``get_distance_along_route`` is :func:`route_distance`. A parking strip is CARLA's ``Parking``
lane type: scenario_runner's right-lane walks (``DynamicObjectCrossing``,
``get_right_driving_lane``) step onto it as onto one more lane, and stop at the sidewalk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pcsg_bench.envs.actors.contacts import Footprint, penetration
from pcsg_bench.envs.road.routes import Route, RouteOption
from pcsg_bench.envs.road.town import Town

__all__ = [
    "JUNCTION_OPTIONS",
    "LanePoint",
    "along_lane",
    "blocked",
    "lane_point",
    "next_turn",
    "offset",
    "right_of",
    "route_distance",
    "route_pose",
]

LANE_SEARCH = 4.5  # [m] lanes are looked up within this of a location
ALONG_ROUTE_REACH = 12.0  # [m] a location this far from every route point is not along it
ROUTE_WINDOW = 150.0  # [m] route distances are searched this far around the expected place
STEP = 1.0  # [m] CARLA's walk steps (``waypoint.next(1.0)``): the first one in a junction
#: Road options of the route points inside a junction.
JUNCTION_OPTIONS = (RouteOption.LEFT, RouteOption.RIGHT, RouteOption.STRAIGHT)


@dataclass(frozen=True)
class LanePoint:
    """A point on a lane's centre line, or on a parking strip beside it.

    Attributes:
        lane: Lane uid (for a parking strip: the outermost lane it runs beside).
        s: Distance along the lane [m].
        x: Position x [m].
        y: Position y [m].
        heading: Heading of the lane there [rad].
        width: Width of the lane (or of the parking strip) [m].
        parking: Whether the point is on the parking strip beside ``lane``.
    """

    lane: int
    s: float
    x: float
    y: float
    heading: float
    width: float
    parking: bool = False

    def shifted(self, right: float, ahead: float = 0.0) -> tuple[float, float]:
        """The point ``right`` metres to the right and ``ahead`` metres ahead of this one."""
        return offset(self.x, self.y, self.heading, -right, ahead)


def offset(x: float, y: float, h: float, left: float, ahead: float = 0.0) -> tuple[float, float]:
    """Point ``ahead`` metres ahead and ``left`` metres to the left of a pose."""
    return (
        x + ahead * math.cos(h) - left * math.sin(h),
        y + ahead * math.sin(h) + left * math.cos(h),
    )


def route_pose(route: Route, s: float) -> tuple[float, float, float, int]:
    """Position, heading and dense index of the route point at (or just after) ``s`` metres."""
    i = int(np.clip(np.searchsorted(route.dense_s, s), 0, len(route.dense) - 1))
    return float(route.dense[i, 0]), float(route.dense[i, 1]), float(route.dense_heading[i]), i


def _point(town: Town, lane: int, s: float) -> LanePoint:
    x, y, h = town.table.pose(lane, s)
    return LanePoint(lane, s, x, y, h, float(town.table.width[lane]))


def lane_point(town: Town, route: Route, x: float, y: float, at: float) -> LanePoint:
    """The centre of the route's lane nearest ``(x, y)`` (``map.get_waypoint``).

    The route's lane at ``at`` route metres is preferred (during a lane change the route runs
    between two lanes); any lane within reach otherwise.

    Raises:
        ValueError: No lane within ``LANE_SEARCH`` of the location.
    """
    hits = town.table.locate(x, y, max_lateral=LANE_SEARCH)
    if not hits:
        raise ValueError(f"no lane near ({x:.1f}, {y:.1f})")
    _x, _y, _h, i = route_pose(route, at)
    lane = int(route.dense_lane[i])
    hit = next((h for h in hits if h.lane == lane), None)
    if hit is None:
        hit = min(hits, key=lambda h: abs(h.lateral))
    return _point(town, hit.lane, hit.s)


def along_lane(
    town: Town, start: LanePoint, distance: float, stop_at_junction: bool = True
) -> LanePoint:
    """The point ``distance`` metres further along the lanes (``waypoint.next``).

    Successive lanes are followed as CARLA's ``waypoint.next(1.0)[-1]`` does (the last of the
    choices at a fork). With ``stop_at_junction`` the walk stops at its first one-metre step
    inside a junction (scenario_runner's ``get_location_in_distance_from_wp``), so a point that
    would lie farther is there. A walk that runs out of lanes stops at the last lane's end. A
    point on a parking strip stays on it (the strip runs beside its lane).
    """
    info = town.lane_info
    lane, s, left = start.lane, start.s, float(distance)
    while True:
        length = float(town.table.length[lane])
        if s + left <= length:
            point = _point(town, lane, s + left)
            break
        left -= length - s
        nxt = info[lane].successors
        if not nxt:
            point = _point(town, lane, length)
            break
        if stop_at_junction and info[nxt[-1]].kind == "connector":
            point = _point(town, nxt[-1], min(STEP, left, float(town.table.length[nxt[-1]])))
            break
        lane, s = nxt[-1], 0.0
    if start.parking:
        return _parking_point(town, point)
    return point


def _parking_point(town: Town, beside: LanePoint) -> LanePoint:
    """The parking strip's centre beside an outermost lane's point."""
    width = float(town.spec.parking_width)
    # The strip lies between the outermost lane's right edge and the curb.
    x, y = beside.shifted(0.5 * beside.width + 0.5 * width)
    return replace(beside, x=x, y=y, width=width, parking=True)


def right_of(town: Town, point: LanePoint) -> LanePoint | None:
    """The lane to the right of a point (``waypoint.get_right_lane()``), ``None`` at the sidewalk.

    Right of the outermost lane of a street with parking strips lies the strip (CARLA's
    ``Parking`` lane); right of the strip, the sidewalk.
    """
    if point.parking:
        return None
    info = town.lane_info[point.lane]
    if info.right is not None:
        hits = town.table.locate(*point.shifted(point.width), max_lateral=LANE_SEARCH)
        hit = next((h for h in hits if h.lane == info.right), None)
        s = hit.s if hit is not None else point.s
        return _point(town, info.right, s)
    if info.kind == "road" and town.roads[info.road].parking:
        return _parking_point(town, point)
    return None


def route_distance(
    route: Route, x: float, y: float, near: float, window: float = ROUTE_WINDOW
) -> float:
    """Route metres of a location: its nearest dense point within ``window`` route metres of
    ``near`` (a route may pass a place twice), ``inf`` when the location is not along the
    route there (scenario_runner's ``get_distance_along_route`` then returns the route's
    length, and a trigger on the location never fires)."""
    lo = int(np.searchsorted(route.dense_s, near - window))
    hi = max(lo + 1, int(np.searchsorted(route.dense_s, near + window)))
    seg = route.dense[lo:hi]
    d2 = (seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2
    i = int(np.argmin(d2))
    if d2[i] > ALONG_ROUTE_REACH**2:
        return math.inf
    return float(route.dense_s[lo + i])


def _layout_footprints(town: Town, x: float, y: float, reach: float) -> list[Footprint]:
    """Footprints of the buildings, poles and parked cars within ``reach`` of a point."""
    out = []
    for table in (town.buildings, town.parked_cars):
        if not len(table):
            continue
        near = np.flatnonzero(
            np.hypot(table.cx - x, table.cy - y)
            < reach + np.hypot(table.half_length, table.half_width)
        )
        out += [
            Footprint(
                float(table.cx[k]),
                float(table.cy[k]),
                float(table.yaw[k]),
                float(table.half_length[k]),
                float(table.half_width[k]),
            )
            for k in near
        ]
    poles = town.poles
    if len(poles):
        near = np.flatnonzero(np.hypot(poles.x - x, poles.y - y) < reach + poles.radius)
        out += [
            Footprint(float(poles.x[k]), float(poles.y[k]), 0.0, poles.radius[k], poles.radius[k])
            for k in near
        ]
    return out


def blocked(town: Town, place: Footprint, others: list[Footprint] = ()) -> bool:
    """Whether a prop or actor cannot spawn at ``place``: it overlaps a building, a pole, a
    parked car or one of ``others`` (CARLA's spawn fails on a collision there)."""
    reach = math.hypot(place.half_length, place.half_width)
    for other in [*_layout_footprints(town, place.x, place.y, reach), *others]:
        if penetration(place, other).depth > 0.0:
            return True
    return False


def next_turn(route, at: float) -> int | None:
    """The road option of the first junction after ``at`` route metres (``None``: none left).

    LB1.0's ``get_scenario_type``: the first route point after the match whose option is not
    lane-follow or a lane change.
    """
    _x, _y, _h, i = route_pose(route, at)
    hits = np.flatnonzero(np.isin(route.dense_option[i:], JUNCTION_OPTIONS))
    return int(route.dense_option[i + hits[0]]) if len(hits) else None
