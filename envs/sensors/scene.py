"""Scene geometry shared by the camera, the LiDAR and the labels.

Every sensor sees the same world through this module:

* :class:`Solids`: vertical box prisms standing on the ground (a footprint rectangle and a
  height): buildings, poles (lamps, signal poles, sign posts), parked cars, background vehicles,
  cyclists, pedestrians (a lying box when knocked down) and static obstacles. The camera and the
  LiDAR ray-cast against them (:func:`cast_footprints`); the labels draw their footprints.
* :class:`GroundMap`: the town's ground drawn once into a north-up image of *surface codes*
  (grass verge, sidewalk, parking strip, road, lane markings, centre line, stop lines, crosswalk
  stripes, footprints). The camera warps it into perspective and colours it with
  :attr:`GroundMap.colors`; the labels warp it into the BEV grid and classify it with
  :attr:`GroundMap.front_class` / :attr:`GroundMap.topdown_class`.
* :class:`SignalFixture` / :class:`StopSignFixture`: the floating street furniture the camera
  draws (signal heads with their lit lamp, mast arms, stop-sign plates). The LiDAR ignores them:
  it carries no colour, and their poles are already solids.
* :class:`StaticScene`: the per-town part (solids, ground, fixtures), built once per town and
  cached (:func:`get_static_scene`).
* :class:`SceneFrame`: the per-step part (dynamic solids, ego pose, time), gathered once per
  step by :func:`gather_frame` and shared by every sensor of the step.

Frames: solids are stored in the world frame; :meth:`Solids.to_ego` expresses them in the ego
frame (x forward, y left, origin at the rear-axle centre on the ground), where every sensor works.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import cv2
import numpy as np

from pcsg_bench.envs.actors.base import ActorKind
from pcsg_bench.envs.render import carriageway_polygons, marking_geometry, rect
from pcsg_bench.envs.road.town_model import ARM_DIRECTIONS, Town

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = [
    "MIN_ARM_LENGTH",
    "SEG_OBJECT",
    "SEG_OTHER",
    "SEG_ROAD",
    "SEG_TERRAIN",
    "GroundMap",
    "SceneFrame",
    "SignalFixture",
    "SolidKind",
    "Solids",
    "StaticScene",
    "StopSignFixture",
    "Surface",
    "cast_footprints",
    "gather_frame",
    "get_static_scene",
]

# Segmentation classes (``docs/contracts.md`` §Labels).
SEG_ROAD = 0  # drivable road
SEG_TERRAIN = 1  # non-drivable ground: sidewalks, parking strips, verges
SEG_OBJECT = 2  # objects on the road: vehicles, cyclists, pedestrians, obstacles, parked cars
SEG_OTHER = 3  # sky, buildings, poles, signs, lights; top-down also markings and crosswalks


class SolidKind:
    """Kind codes of :attr:`Solids.kind`."""

    BUILDING = 0
    POLE = 1
    PARKED_CAR = 2
    CAR = 3
    CYCLIST = 4
    PEDESTRIAN = 5
    PEDESTRIAN_DOWN = 6
    OBSTACLE = 7


class Surface:
    """Surface codes of :attr:`GroundMap.index` (one byte per map cell)."""

    GRASS = 0
    SIDEWALK = 1
    PARKING = 2
    ROAD = 3
    LANE_MARKING = 4
    CENTER_LINE = 5
    STOP_LINE = 6
    CROSSWALK = 7
    BUILDING = 8
    POLE = 9
    PARKED_CAR = 10


# RGB colours of the surfaces (the camera renders RGB directly; the observation is RGB).
_SURFACE_STYLE = {
    # code: (rgb, front class, top-down class)
    Surface.GRASS: ((92, 124, 78), SEG_TERRAIN, SEG_TERRAIN),
    Surface.SIDEWALK: ((168, 165, 158), SEG_TERRAIN, SEG_TERRAIN),
    Surface.PARKING: ((108, 108, 112), SEG_TERRAIN, SEG_TERRAIN),
    Surface.ROAD: ((78, 78, 82), SEG_ROAD, SEG_ROAD),
    Surface.LANE_MARKING: ((232, 232, 232), SEG_ROAD, SEG_OTHER),
    Surface.CENTER_LINE: ((226, 190, 40), SEG_ROAD, SEG_OTHER),
    Surface.STOP_LINE: ((240, 240, 240), SEG_ROAD, SEG_OTHER),
    Surface.CROSSWALK: ((236, 236, 236), SEG_ROAD, SEG_OTHER),
    # Footprints are hidden under their solids in the camera; the colours only show if a
    # solid is culled (far away), so they resemble what stands there from above.
    Surface.BUILDING: ((120, 110, 100), SEG_OTHER, SEG_OTHER),
    Surface.POLE: ((168, 165, 158), SEG_TERRAIN, SEG_OTHER),
    Surface.PARKED_CAR: ((108, 108, 112), SEG_OBJECT, SEG_OBJECT),
}

_SHIFT = 3  # sub-pixel bits for cv2 drawing
_SCALE = 1 << _SHIFT

# Facade colours (RGB) of buildings, car paints and clothes, chosen per solid from its id.
_FACADES = np.array(
    [
        (158, 136, 114),
        (176, 166, 146),
        (128, 116, 108),
        (188, 176, 162),
        (146, 122, 100),
        (116, 126, 138),
        (166, 154, 152),
        (134, 92, 76),
    ],
    dtype=np.float64,
)
_PAINTS = np.array(
    [
        (176, 30, 32),
        (34, 64, 160),
        (222, 222, 222),
        (34, 34, 38),
        (150, 156, 162),
        (40, 112, 64),
        (204, 170, 40),
        (110, 30, 40),
        (90, 100, 118),
        (230, 120, 30),
    ],
    dtype=np.float64,
)
_CLOTHES = np.array(
    [
        (200, 40, 40),
        (40, 90, 200),
        (230, 200, 40),
        (40, 160, 80),
        (230, 230, 230),
        (160, 60, 160),
        (240, 130, 30),
        (60, 60, 60),
    ],
    dtype=np.float64,
)
NUM_BANDS = 4  # colour bands per solid side
_GLASS = (46, 56, 70)
_TYRES = (34, 34, 36)
_SHOES = (30, 28, 28)
_SKIN = (222, 182, 150)
_TROUSERS = (48, 50, 72)
_BIKE = (44, 44, 48)
_POLE = (72, 72, 78)


@dataclass
class Solids:
    """Vertical box prisms standing on the ground (one entry per solid, arrays of length n).

    Attributes:
        x: Footprint centre x [m].
        y: Footprint centre y [m].
        yaw: Footprint heading [rad] (the ``length`` axis).
        half_length: Half the footprint length [m].
        half_width: Half the footprint width [m].
        height: Top above the ground [m].
        kind: :class:`SolidKind` code (int8).
        seg: Segmentation class (``SEG_OBJECT`` or ``SEG_OTHER``, uint8).
        band_z: (n, 3) ascending heights [m] splitting each side into four colour bands (e.g. a
            car's tyres, body, windows, roof edge; a pedestrian's shoes, legs, torso, head).
        band_rgb: (n, 4, 3) RGB colour of each band from the bottom (float 0..255); the roof
            takes the top band's colour.
        ident: Actor id (dynamic solids) or a static index (layout), for tests and colours.
    """

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    half_length: np.ndarray
    half_width: np.ndarray
    height: np.ndarray
    kind: np.ndarray
    seg: np.ndarray
    band_z: np.ndarray
    band_rgb: np.ndarray
    ident: np.ndarray

    def __len__(self) -> int:
        return len(self.x)

    @staticmethod
    def empty() -> Solids:
        """No solids."""
        z = np.zeros(0)
        return Solids(
            z,
            z,
            z,
            z,
            z,
            z,
            np.zeros(0, np.int8),
            np.zeros(0, np.uint8),
            np.zeros((0, NUM_BANDS - 1)),
            np.zeros((0, NUM_BANDS, 3)),
            np.zeros(0, np.int64),
        )

    @staticmethod
    def from_rows(rows: list[tuple]) -> Solids:
        """Build from rows ``(x, y, yaw, hl, hw, h, kind, seg, band_z (3,), band_rgb (4, 3), ident)``."""
        if not rows:
            return Solids.empty()
        cols = list(zip(*rows, strict=True))
        return Solids(
            np.asarray(cols[0], np.float64),
            np.asarray(cols[1], np.float64),
            np.asarray(cols[2], np.float64),
            np.asarray(cols[3], np.float64),
            np.asarray(cols[4], np.float64),
            np.asarray(cols[5], np.float64),
            np.asarray(cols[6], np.int8),
            np.asarray(cols[7], np.uint8),
            np.asarray(cols[8], np.float64).reshape(-1, NUM_BANDS - 1),
            np.asarray(cols[9], np.float64).reshape(-1, NUM_BANDS, 3),
            np.asarray(cols[10], np.int64),
        )

    def take(self, idx: np.ndarray) -> Solids:
        """The solids at ``idx`` (an index or boolean array)."""
        return Solids(
            self.x[idx],
            self.y[idx],
            self.yaw[idx],
            self.half_length[idx],
            self.half_width[idx],
            self.height[idx],
            self.kind[idx],
            self.seg[idx],
            self.band_z[idx],
            self.band_rgb[idx],
            self.ident[idx],
        )

    @staticmethod
    def concat(parts: list[Solids]) -> Solids:
        """Concatenate several solid sets."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return Solids.empty()
        if len(parts) == 1:
            return parts[0]
        return Solids(
            *(
                np.concatenate([getattr(p, name) for p in parts])
                for name in (
                    "x",
                    "y",
                    "yaw",
                    "half_length",
                    "half_width",
                    "height",
                    "kind",
                    "seg",
                    "band_z",
                    "band_rgb",
                    "ident",
                )
            )
        )

    @property
    def radius(self) -> np.ndarray:
        """Radius of each footprint's bounding circle [m]."""
        return np.hypot(self.half_length, self.half_width)

    def to_ego(self, origin: tuple[float, float], yaw: float) -> Solids:
        """The same solids with centres and yaws in the frame at ``origin`` heading ``yaw``."""
        c, s = math.cos(yaw), math.sin(yaw)
        dx = self.x - origin[0]
        dy = self.y - origin[1]
        return Solids(
            dx * c + dy * s,
            -dx * s + dy * c,
            self.yaw - yaw,
            self.half_length,
            self.half_width,
            self.height,
            self.kind,
            self.seg,
            self.band_z,
            self.band_rgb,
            self.ident,
        )

    def corners(self) -> np.ndarray:
        """Footprint corners (n, 4, 2) in the solids' frame (counter-clockwise)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        lx = np.array([1.0, -1.0, -1.0, 1.0])[None, :] * self.half_length[:, None]
        ly = np.array([1.0, 1.0, -1.0, -1.0])[None, :] * self.half_width[:, None]
        x = self.x[:, None] + lx * c[:, None] - ly * s[:, None]
        y = self.y[:, None] + lx * s[:, None] + ly * c[:, None]
        return np.stack([x, y], axis=-1)


@dataclass
class RayHits:
    """Ray/footprint intersections of :func:`cast_footprints` (arrays of shape (rays, solids)).

    Attributes:
        t_in: Ray parameter where the ray enters the footprint (``inf`` on a miss; 0 when the
            origin is inside).
        t_out: Ray parameter where it leaves (``inf`` on a miss).
        face: Entry side: 0 = +length side, 1 = -length, 2 = +width (left), 3 = -width.
    """

    t_in: np.ndarray
    t_out: np.ndarray
    face: np.ndarray


def cast_footprints(
    origin: tuple[float, float], dirs: np.ndarray, solids: Solids, t_max: float
) -> RayHits:
    """Intersect 2-D rays from one origin with every footprint rectangle (slab test).

    Args:
        origin: Common ray origin (x, y), in the solids' frame [m].
        dirs: (R, 2) ray directions; the ray parameter ``t`` is in units of these vectors
            (unit vectors give metres; the camera uses a unit forward component, so ``t`` is
            the forward depth).
        solids: The footprints.
        t_max: Hits entering beyond this parameter count as misses.

    Returns:
        The hits, (R, n) arrays.
    """
    c, s = np.cos(solids.yaw), np.sin(solids.yaw)
    ox = origin[0] - solids.x
    oy = origin[1] - solids.y
    olx = ox * c + oy * s  # origin in each footprint's frame (n,)
    oly = -ox * s + oy * c
    dx = dirs[:, 0:1]
    dy = dirs[:, 1:2]
    dlx = dx * c + dy * s  # (R, n)
    dly = dy * c - dx * s
    # Zero components would give 0 * inf = nan; a tiny value gives the right infinite slabs.
    dlx[np.abs(dlx) < 1e-12] = 1e-12
    dly[np.abs(dly) < 1e-12] = 1e-12
    ix = 1.0 / dlx
    iy = 1.0 / dly
    hl, hw = solids.half_length, solids.half_width
    ax = (-hl - olx) * ix
    bx = (hl - olx) * ix
    ay = (-hw - oly) * iy
    by = (hw - oly) * iy
    nx = np.minimum(ax, bx)
    fx = np.maximum(ax, bx)
    ny = np.minimum(ay, by)
    fy = np.maximum(ay, by)
    t_in = np.maximum(nx, ny)
    t_out = np.minimum(fx, fy)
    miss = (t_out <= np.maximum(t_in, 0.0)) | (t_in > t_max)
    xface = nx > ny
    # Entering across the -length side when moving along +length, etc.
    face = np.where(xface, (dlx > 0).view(np.int8), 2 + (dly > 0).view(np.int8))
    t_in = np.maximum(t_in, 0.0)
    t_in[miss] = np.inf
    t_out[miss] = np.inf
    return RayHits(t_in, t_out, face.astype(np.int8))


# --------------------------------------------------------------------------- ground map
class GroundMap:
    """The ground of a town as a north-up image of :class:`Surface` codes.

    Cell ``(row, col)`` covers world ``x in [x0 + col/ppm, x0 + (col+1)/ppm)`` and
    ``y in [y1 - (row+1)/ppm, y1 - row/ppm)`` where ``(x0, y0, x1, y1)`` are the town bounds.

    Args:
        town: The town.
        px_per_m: Resolution [cells/m].
    """

    def __init__(self, town: Town, px_per_m: float = 8.0) -> None:
        if px_per_m <= 0:
            raise ValueError("GroundMap px_per_m must be positive")
        self.town = town
        self.ppm = float(px_per_m)
        x0, y0, x1, y1 = town.bounds
        self.origin = (float(x0), float(y0))
        self.width = math.ceil((x1 - x0) * self.ppm)
        self.height = math.ceil((y1 - y0) * self.ppm)
        codes = max(_SURFACE_STYLE) + 1
        self.colors = np.zeros((256, 3), np.uint8)
        self.front_class = np.full(256, SEG_TERRAIN, np.uint8)
        self.topdown_class = np.full(256, SEG_TERRAIN, np.uint8)
        for code, (rgb, front, top) in _SURFACE_STYLE.items():
            self.colors[code] = rgb
            self.front_class[code] = front
            self.topdown_class[code] = top
        self.num_codes = codes
        self.index = self._draw()

    # world -> map index coordinates (pixel centres at integers, as OpenCV samples)
    def world_to_index_matrix(self) -> np.ndarray:
        """3x3 affine matrix mapping world ``(x, y, 1)`` to map index coordinates (col, row)."""
        p = self.ppm
        x0, y0 = self.origin
        return np.array(
            [[p, 0.0, -x0 * p - 0.5], [0.0, -p, self.height + y0 * p - 0.5], [0.0, 0.0, 1.0]]
        )

    def _px(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64)
        col = (p[..., 0] - self.origin[0]) * self.ppm - 0.5
        row = self.height - (p[..., 1] - self.origin[1]) * self.ppm - 0.5
        return np.round(np.stack([col, row], axis=-1) * _SCALE).astype(np.int32)

    def _fill(self, img: np.ndarray, polys, code: int) -> None:
        # One call per polygon: fillPoly's even-odd rule would cancel overlapping polygons.
        for poly in polys:
            cv2.fillPoly(img, [self._px(poly)], code, lineType=cv2.LINE_8, shift=_SHIFT)

    def _line(self, img: np.ndarray, points: np.ndarray, code: int, width_m: float) -> None:
        thick = max(1, round(width_m * self.ppm))
        cv2.polylines(img, [self._px(points)], False, code, thick, cv2.LINE_8, _SHIFT)

    def _draw(self) -> np.ndarray:
        town = self.town
        img = np.full((self.height, self.width), Surface.GRASS, np.uint8)
        self._fill(img, town.sidewalks, Surface.SIDEWALK)
        self._fill(img, town.parking_strips, Surface.PARKING)
        self._fill(img, carriageway_polygons(town), Surface.ROAD)
        m = marking_geometry(town)
        for line in m.center_lines:
            self._line(img, line, Surface.CENTER_LINE, 0.2)
        for dash in m.lane_dashes:
            self._line(img, dash, Surface.LANE_MARKING, 0.15)
        self._fill(img, m.zebra, Surface.CROSSWALK)
        for line in m.stop_lines:
            self._line(img, line, Surface.STOP_LINE, 0.4)
        self._fill(img, [rect(*b[:5]) for b in town.buildings], Surface.BUILDING)
        self._fill(img, [rect(*c) for c in town.parked_cars], Surface.PARKED_CAR)
        for px, py, r, _h in town.poles:
            self._fill(img, [rect(px, py, r, r, 0.0)], Surface.POLE)
        return img


# -------------------------------------------------------------------------- fixtures
@dataclass(frozen=True)
class SignalFixture:
    """A traffic-light head on a mast arm, facing one approach of a signalised junction.

    Attributes:
        junction: Junction id.
        arm: Approach arm it governs.
        head: Centre of the head (x, y, z) [m].
        facing: Unit vector (x, y) the lamps face (towards the approaching traffic).
        pole: Foot of the pole (x, y) [m].
    """

    junction: int
    arm: str
    head: tuple[float, float, float]
    facing: tuple[float, float]
    pole: tuple[float, float]


@dataclass(frozen=True)
class StopSignFixture:
    """A stop-sign plate on its post, facing one approach.

    Attributes:
        junction: Junction id.
        arm: Approach arm.
        center: Plate centre (x, y, z) [m].
        facing: Unit vector (x, y) of the sign's front (towards the approaching traffic).
    """

    junction: int
    arm: str
    center: tuple[float, float, float]
    facing: tuple[float, float]


# Fixture dimensions [m].
HEAD_WIDTH = 0.5
HEAD_DEPTH = 0.35
HEAD_HEIGHT = 1.3
LAMP_RADIUS = 0.16
LAMP_SPACING = 0.4
ARM_THICKNESS = 0.14
MIN_ARM_LENGTH = 0.05  # shorter mast arms (a head right above its pole) are not drawn
STOP_PLATE_RADIUS = 0.45  # circumradius of the octagon
STOP_PLATE_Z = 2.05  # plate centre above the ground
STOP_PLATE_OFFSET = 0.1  # plate in front of its post's axis (the post has a 0.06 m radius)


class StaticScene:
    """Everything static the sensors see in one town (built once per town, see below).

    Attributes:
        town: The town.
        solids: Buildings, poles and parked cars (world frame).
        ground: The ground map.
        signals: Signal heads.
        stop_signs: Stop-sign plates.
    """

    def __init__(self, town: Town, ground_px_per_m: float = 8.0) -> None:
        self.town = town
        self.ground = GroundMap(town, ground_px_per_m)
        rows = []
        for k, (cx, cy, hl, hw, yaw, h) in enumerate(town.buildings):
            facade = _FACADES[k % len(_FACADES)]
            rows.append(
                (
                    cx,
                    cy,
                    yaw,
                    hl,
                    hw,
                    h,
                    SolidKind.BUILDING,
                    SEG_OTHER,
                    (0.4, 3.5, h - 0.6),
                    (facade * 0.5, facade * 0.72, facade, np.minimum(facade * 1.15, 255)),
                    1_000_000 + k,
                )
            )
        pole = np.asarray(_POLE, np.float64)
        for k, (px, py, r, h) in enumerate(town.poles):
            rows.append(
                (
                    px,
                    py,
                    0.0,
                    r,
                    r,
                    h,
                    SolidKind.POLE,
                    SEG_OTHER,
                    (0.0, 0.0, 0.0),
                    (pole,) * 4,
                    2_000_000 + k,
                )
            )
        for k, (cx, cy, hl, hw, yaw) in enumerate(town.parked_cars):
            rows.append(_car_row(cx, cy, yaw, hl, hw, 1.5, SolidKind.PARKED_CAR, 3_000_000 + k))
        self.solids = Solids.from_rows(rows)
        self.signals: list[SignalFixture] = []
        self.stop_signs: list[StopSignFixture] = []
        for j in town.junctions:
            for name, arm in j.arms.items():
                u = ARM_DIRECTIONS[name]
                if arm.signal_head is not None and arm.signal_pole is not None:
                    self.signals.append(
                        SignalFixture(j.id, name, tuple(arm.signal_head), u, tuple(arm.signal_pole))
                    )
                if arm.stop_sign is not None:
                    x = arm.stop_sign[0] + u[0] * STOP_PLATE_OFFSET
                    y = arm.stop_sign[1] + u[1] * STOP_PLATE_OFFSET
                    self.stop_signs.append(StopSignFixture(j.id, name, (x, y, STOP_PLATE_Z), u))
        self.signal_xy = np.array([s.head[:2] for s in self.signals], np.float64).reshape(-1, 2)
        self.stop_xy = np.array([s.center[:2] for s in self.stop_signs], np.float64).reshape(-1, 2)


@lru_cache(maxsize=4)
def get_static_scene(town: Town, ground_px_per_m: float = 8.0) -> StaticScene:
    """The (per-process cached) static scene of a town.

    The ground map is the largest part (one byte per cell: about 50 MB for ``town05-like`` at
    8 cells/m); four towns are kept.
    """
    return StaticScene(town, ground_px_per_m)


# --------------------------------------------------------------------------- dynamics
def _car_row(x, y, yaw, hl, hw, h, kind, ident) -> tuple:
    paint = _PAINTS[int(ident) % len(_PAINTS)]
    # Cars: tyres, body, windows, roof edge; vans and trucks have a taller body.
    bands = (0.32, 0.55 * h, 0.9 * h) if h < 2.0 else (0.4, 0.46 * h, 0.73 * h)
    glass = np.asarray(_GLASS, float)
    return (
        x,
        y,
        yaw,
        hl,
        hw,
        h,
        kind,
        SEG_OBJECT,
        bands,
        (np.asarray(_TYRES, float), paint, glass, paint),
        ident,
    )


def _actor_rows(world: World) -> list[tuple]:
    rows = []
    skin = np.asarray(_SKIN, float)
    for v in world.traffic.vehicles:
        x, y = float(v.position[0]), float(v.position[1])
        hl, hw = 0.5 * v.LENGTH, 0.5 * v.WIDTH
        if v.kind == ActorKind.CYCLIST:
            shirt = _CLOTHES[v.actor_id % len(_CLOTHES)]
            rows.append(
                (
                    x,
                    y,
                    v.heading,
                    hl,
                    hw,
                    v.height,
                    SolidKind.CYCLIST,
                    SEG_OBJECT,
                    (0.75, 1.45, v.height),
                    (np.asarray(_BIKE, float), shirt, skin, skin),
                    v.actor_id,
                )
            )
        else:
            rows.append(_car_row(x, y, v.heading, hl, hw, v.height, SolidKind.CAR, v.actor_id))
    for p in world.pedestrians.peds:
        x, y = float(p.position[0]), float(p.position[1])
        shirt = _CLOTHES[p.actor_id % len(_CLOTHES)]
        if p.down_until > 0:
            # Knocked down: lying on the ground along its heading.
            rows.append(
                (
                    x,
                    y,
                    p.heading,
                    0.5 * p.HEIGHT,
                    0.25,
                    0.35,
                    SolidKind.PEDESTRIAN_DOWN,
                    SEG_OBJECT,
                    (0.0, 0.0, 0.0),
                    (shirt,) * 4,
                    p.actor_id,
                )
            )
        else:
            rows.append(
                (
                    x,
                    y,
                    p.heading,
                    0.5 * p.LENGTH,
                    0.5 * p.WIDTH,
                    p.height,
                    SolidKind.PEDESTRIAN,
                    SEG_OBJECT,
                    (0.08, 0.85, 1.5),
                    (np.asarray(_SHOES, float), np.asarray(_TROUSERS, float), shirt, skin),
                    p.actor_id,
                )
            )
    for ob in world.obstacles:
        x, y = float(ob.position[0]), float(ob.position[1])
        hl, hw, h = 0.5 * ob.LENGTH, 0.5 * ob.WIDTH, ob.height
        label = getattr(ob, "label", "")
        if any(word in label for word in ("car", "van", "truck", "vehicle")):
            row = _car_row(x, y, ob.heading, hl, hw, h, SolidKind.OBSTACLE, ob.actor_id)
        else:
            row = (
                x,
                y,
                ob.heading,
                hl,
                hw,
                h,
                SolidKind.OBSTACLE,
                SEG_OBJECT,
                (h / 4, h / 2, 3 * h / 4),
                _obstacle_colors(label),
                ob.actor_id,
            )
        rows.append(row)
    return rows


def _obstacle_colors(label: str) -> tuple[np.ndarray, ...]:
    """Band colours of a static obstacle from its label (cones and barriers are striped)."""
    orange, white = np.array((240, 110, 20), float), np.array((240, 240, 240), float)
    if "cone" in label:
        return orange, white, orange, orange
    if "barrier" in label or "barricade" in label:
        red = np.array((200, 30, 30), float)
        return red, white, red, white
    brown = np.array((120, 90, 60), float)
    return brown * 0.8, brown, brown * 0.85, brown


@dataclass
class SceneFrame:
    """What the sensors see at one instant.

    Attributes:
        world: The world (signal states and time are read from it).
        time: Simulated time [s].
        origin: Ego-frame origin: the ego's rear-axle centre in the world (x, y) [m].
        yaw: Ego heading [rad].
        rear_axle_offset: Distance from the footprint centre back to the rear axle [m].
        dynamic: Vehicles, cyclists, pedestrians and obstacles (world frame).
    """

    world: World
    time: float
    origin: tuple[float, float]
    yaw: float
    rear_axle_offset: float
    dynamic: Solids

    def fingerprint(self) -> tuple:
        """A hashable summary; equal fingerprints mean identical sensor outputs."""
        d = self.dynamic
        return (
            id(self.world),
            self.time,
            tuple(self.world.signals.offset.values()),
            self.origin,
            self.yaw,
            d.x.tobytes(),
            d.y.tobytes(),
            d.yaw.tobytes(),
            d.height.tobytes(),
            d.kind.tobytes(),
            d.ident.tobytes(),
        )


def gather_frame(world: World) -> SceneFrame:
    """Collect the dynamic solids and the ego pose of the current step (once per step).

    Raises:
        ValueError: If the world has no ego.
    """
    ego = world.ego
    if ego is None:
        raise ValueError("the world has no ego: call world.spawn_ego() before rendering sensors")
    return SceneFrame(
        world=world,
        time=float(world.time),
        origin=ego.rear_axle,
        yaw=float(ego.heading),
        rear_axle_offset=float(ego.spec.rear_axle_offset),
        dynamic=Solids.from_rows(_actor_rows(world)),
    )
