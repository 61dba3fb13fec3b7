"""The roadside: sidewalks, parking strips, parked cars, buildings, street lamps and posts.

* Sidewalk and parking-strip polygons (for rendering and the sensors' ground map): a band along
  each side of every road, and L-shaped corners joining the streets' sidewalks at junctions.
* Buildings: each city block (between the sidewalks, set back by ``BUILDING_SETBACK``) is cut into
  1–3 × 1–3 lots separated by random gaps; each large enough lot gets a building of random height,
  except near the ring road's corner curves.
* Poles: a signal pole per signal head, a post per stop sign, and street lamps every
  ``lamp_spacing`` metres along both sidewalks of every road.
* Parked cars along both parking strips of roads with parking, at exponential gaps.
"""

from __future__ import annotations

import math

import numpy as np

from pcsg_bench.envs.road.town_builder.layout import Grid
from pcsg_bench.envs.road.town_builder.plane import Vec, add, band_polygon, offset_polyline
from pcsg_bench.envs.road.town_model import (
    ARM_DIRECTIONS,
    CCW_NEXT,
    OPPOSITE,
    Buildings,
    Junction,
    ParkedCars,
    Poles,
    Road,
)
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = [
    "BUILDING_GAP_MAX",
    "BUILDING_GAP_MIN",
    "BUILDING_MIN_SIDE",
    "BUILDING_SETBACK",
    "LAMP_END_MARGIN",
    "LAMP_HEIGHT",
    "LAMP_RADIUS",
    "LOTS_PER_SIDE_MAX",
    "PARKED_CAR_HALF_LENGTH",
    "PARKED_CAR_HALF_WIDTH",
    "PARKED_CAR_MIN_SPACING",
    "PARKING_END_MARGIN",
    "RING_CORNER_CLEARANCE",
    "SIGNAL_POLE_HEIGHT",
    "SIGNAL_POLE_RADIUS",
    "SIGN_POST_HEIGHT",
    "SIGN_POST_RADIUS",
    "place_buildings",
    "place_parked_cars",
    "place_poles",
    "surfaces",
]

# Buildings [m].
BUILDING_SETBACK = 3.0  # between a sidewalk's outer edge and the block's buildings
LOTS_PER_SIDE_MAX = 3  # a block is cut into 1..3 lots along x and along y
BUILDING_GAP_MIN = 2.0  # gap between neighbouring buildings, drawn in [min, max]
BUILDING_GAP_MAX = 6.0
BUILDING_MIN_SIDE = 6  # lots narrower than this (either side) stay empty
RING_CORNER_CLEARANCE = 4.0  # beyond the ring road's corner curve and its sidewalk
# Poles [m].
SIGNAL_POLE_RADIUS = 0.2
SIGNAL_POLE_HEIGHT = 6.0
SIGN_POST_RADIUS = 0.06
SIGN_POST_HEIGHT = 2.4
LAMP_RADIUS = 0.15
LAMP_HEIGHT = 7.0
LAMP_OUTER_INSET = 0.4  # lamp inside the sidewalk's outer edge
LAMP_END_MARGIN = 12.0  # no lamp closer than this to a road's ends
# Parked cars [m].
PARKED_CAR_HALF_LENGTH = 2.25
PARKED_CAR_HALF_WIDTH = 0.95
PARKED_CAR_MIN_SPACING = 6.5  # centre to centre; an exponential gap is added
PARKING_END_MARGIN = 10.0  # no parked car centre closer than this to a strip's ends


# ----------------------------------------------------------------------------- buildings
def place_buildings(grid: Grid, rng: np.random.Generator) -> Buildings:
    """The buildings of every city block (draws lot counts, gaps and heights from ``rng``)."""
    s = grid.spec
    buildings = []
    for i in range(s.columns - 1):
        for j in range(s.rows - 1):
            x0, x1, y0, y1 = _block_extent(grid, i, j)
            nx = int(rng.integers(1, LOTS_PER_SIDE_MAX + 1))
            ny = int(rng.integers(1, LOTS_PER_SIDE_MAX + 1))
            xe = np.linspace(x0, x1, nx + 1)
            ye = np.linspace(y0, y1, ny + 1)
            for a in range(nx):
                for b in range(ny):
                    gap = rng.uniform(BUILDING_GAP_MIN, BUILDING_GAP_MAX)
                    bx0, bx1 = xe[a] + gap / 2, xe[a + 1] - gap / 2
                    by0, by1 = ye[b] + gap / 2, ye[b + 1] - gap / 2
                    if bx1 - bx0 < BUILDING_MIN_SIDE or by1 - by0 < BUILDING_MIN_SIDE:
                        continue
                    cx, cy = (bx0 + bx1) / 2, (by0 + by1) / 2
                    if _near_ring_corner(grid, bx0, by0, bx1, by1):
                        continue
                    h = rng.uniform(s.building_height_min, s.building_height_max)
                    buildings.append((cx, cy, (bx1 - bx0) / 2, (by1 - by0) / 2, 0.0, h))
    return Buildings.from_rows(buildings)


def _block_extent(grid: Grid, i: int, j: int) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` of block (i, j) inside its sidewalks and setback [m]."""
    return (
        _inner_edge(grid, grid.xs[i], grid.n_v[i], grid.park_v[i], 1.0),
        _inner_edge(grid, grid.xs[i + 1], grid.n_v[i + 1], grid.park_v[i + 1], -1.0),
        _inner_edge(grid, grid.ys[j], grid.n_h[j], grid.park_h[j], 1.0),
        _inner_edge(grid, grid.ys[j + 1], grid.n_h[j + 1], grid.park_h[j + 1], -1.0),
    )


def _inner_edge(grid: Grid, line: float, lanes: int, parking: bool, sign: float) -> float:
    """Where a block's buildings may start, from a street line towards the block (``sign`` ±1).

    Past the street's lanes, parking strip, sidewalk and the setback [m].
    """
    s = grid.spec
    park = s.parking_width if parking else 0
    return (
        line
        + sign * (lanes * s.lane_width)
        + sign * park
        + sign * s.sidewalk_width
        + sign * BUILDING_SETBACK
    )


def _near_ring_corner(grid: Grid, x0: float, y0: float, x1: float, y1: float) -> bool:
    """Whether a rectangle comes close to one of the ring road's corner curves."""
    s = grid.spec
    keep_out = (
        s.corner_radius + 2 * s.lane_width * s.ring_lanes + s.sidewalk_width + RING_CORNER_CLEARANCE
    )
    for n in grid.corners:
        cx, cy = grid.node_pos(n)
        dx = max(x0 - cx, 0.0, cx - x1)
        dy = max(y0 - cy, 0.0, cy - y1)
        if math.hypot(dx, dy) < keep_out:
            return True
    return False


# --------------------------------------------------------------------------------- poles
def place_poles(spec: TownSpec, junctions: list[Junction], roads: list[Road]) -> Poles:
    """Signal poles and stop-sign posts of every arm, then the street lamps of every road."""
    poles = []
    for j in junctions:
        for arm in j.arms.values():
            if arm.signal_pole is not None:
                poles.append((*arm.signal_pole, SIGNAL_POLE_RADIUS, SIGNAL_POLE_HEIGHT))
            if arm.stop_sign is not None:
                poles.append((*arm.stop_sign, SIGN_POST_RADIUS, SIGN_POST_HEIGHT))
    if spec.lamp_spacing > 0:
        for road in roads:
            for sign in (1.0, -1.0):
                offset = sign * (road.curb + spec.sidewalk_width - LAMP_OUTER_INSET)
                line = offset_polyline(road.centerline, offset)
                seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
                cum = np.concatenate([[0.0], np.cumsum(seg)])
                for d in np.arange(LAMP_END_MARGIN, cum[-1] - LAMP_END_MARGIN, spec.lamp_spacing):
                    p = np.array([np.interp(d, cum, line[:, 0]), np.interp(d, cum, line[:, 1])])
                    poles.append((p[0], p[1], LAMP_RADIUS, LAMP_HEIGHT))
    return Poles.from_rows(poles)


# --------------------------------------------------------------------------- parked cars
def place_parked_cars(spec: TownSpec, roads: list[Road], rng: np.random.Generator) -> ParkedCars:
    """Cars along both parking strips of every road with parking (gaps drawn from ``rng``)."""
    parked = []
    mean_gap = 1.0 / max(spec.parked_car_density, 1e-6)  # [m] (density 0: practically none)
    for road in roads:
        if not road.parking:
            continue
        for direction in (0, 1):
            line = road.centerline if direction == 0 else road.centerline[::-1]
            lat = -(road.n_lanes * spec.lane_width + spec.parking_width / 2)  # right of travel
            pts = offset_polyline(line, lat)
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            d = PARKING_END_MARGIN + rng.exponential(mean_gap)
            while d < cum[-1] - PARKING_END_MARGIN:
                k = int(np.searchsorted(cum, d)) - 1
                p = pts[k] + (pts[k + 1] - pts[k]) * ((d - cum[k]) / max(seg[k], 1e-9))
                yaw = math.atan2(pts[k + 1][1] - pts[k][1], pts[k + 1][0] - pts[k][0])
                parked.append((p[0], p[1], PARKED_CAR_HALF_LENGTH, PARKED_CAR_HALF_WIDTH, yaw))
                d += PARKED_CAR_MIN_SPACING + rng.exponential(mean_gap)
    return ParkedCars.from_rows(parked)


# ------------------------------------------------------------------------------ surfaces
def surfaces(
    spec: TownSpec, junctions: list[Junction], roads: list[Road]
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Sidewalk and parking-strip polygons for rendering."""
    sw = spec.sidewalk_width
    sidewalks, strips = [], []
    for road in roads:
        (ja, aa), (jb, ab) = road.ends
        JA, JB = junctions[ja], junctions[jb]
        ext0 = add(JA.center, ARM_DIRECTIONS[aa], JA.r_crosswalk)
        ext1 = add(JB.center, ARM_DIRECTIONS[ab], JB.r_crosswalk)
        line = np.concatenate([[ext0], road.centerline, [ext1]])
        for sign in (1.0, -1.0):
            side = offset_polyline(line, sign * (road.curb + sw / 2))
            sidewalks.append(band_polygon(side, sw / 2, sw / 2))
            if road.parking:
                mid = offset_polyline(line, sign * (road.curb - spec.parking_width / 2))
                strips.append(band_polygon(mid, spec.parking_width / 2, spec.parking_width / 2))
    for j in junctions:
        sidewalks += _corner_sidewalks(j, sw)
    return sidewalks, strips


def _corner_sidewalks(j: Junction, sw: float) -> list[np.ndarray]:
    """The sidewalk polygons of a junction's corners.

    L-shapes join the streets' sidewalks (the carriageway drawn on top cuts the curb fillets out
    of them); a straight strip runs past a T-junction's missing arm.
    """
    out = []
    for name in ARM_DIRECTIONS:
        nxt = CCW_NEXT[name]
        a1, a2 = j.arms.get(name), j.arms.get(nxt)
        u1, u2 = ARM_DIRECTIONS[name], ARM_DIRECTIONS[nxt]
        if a1 is not None and a2 is not None:
            for lo1, hi1, lo2, hi2 in (
                (a2.curb, j.r_crosswalk, a1.curb, a1.curb + sw),
                (a2.curb, a2.curb + sw, a1.curb, j.r_crosswalk),
            ):
                out.append(_junction_rect(j, u1, u2, lo1, hi1, lo2, hi2))
        elif a1 is None and a2 is not None and OPPOSITE[nxt] in j.arms:
            # Arm ``name`` is missing: the through street (along ``nxt``) keeps its sidewalk.
            out.append(
                _junction_rect(j, u2, u1, -j.r_crosswalk, j.r_crosswalk, a2.curb, a2.curb + sw)
            )
    return out


def _junction_rect(
    j: Junction, u1: Vec, u2: Vec, lo1: float, hi1: float, lo2: float, hi2: float
) -> np.ndarray:
    """Rectangle spanning [lo1, hi1] along ``u1`` and [lo2, hi2] along ``u2`` from a junction centre."""
    return np.asarray(
        [
            add(add(j.center, u1, lo1), u2, lo2),
            add(add(j.center, u1, hi1), u2, lo2),
            add(add(j.center, u1, hi1), u2, hi2),
            add(add(j.center, u1, lo1), u2, hi2),
        ]
    )
