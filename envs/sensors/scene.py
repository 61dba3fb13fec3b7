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
from typing import TYPE_CHECKING, NamedTuple

import cv2
import numpy as np

from pcsg_bench.envs.actors.base import ActorKind, StaticObstacle
from pcsg_bench.envs.render import carriageway_polygons, marking_geometry, rect
from pcsg_bench.envs.road.town_model import (
    ARM_DIRECTIONS,
    BUILDING_ID_BASE,
    PARKED_CAR_HEIGHT,
    PARKED_CAR_ID_BASE,
    POLE_ID_BASE,
    Buildings,
    Poles,
    Town,
)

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
    "SolidRow",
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
    DEBRIS = 8  # flat props on the road (ControlLoss): seen, not an object to avoid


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
# Marking widths on the ground map [m].
_CENTER_LINE_WIDTH = 0.2
_LANE_MARKING_WIDTH = 0.15
_STOP_LINE_WIDTH = 0.4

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
SUN_AZIMUTH = math.radians(-50.0)  # the sun's direction in the world frame (south-east)
_GLASS = (46, 56, 70)
_TYRES = (34, 34, 36)
_SHOES = (30, 28, 28)
_SKIN = (222, 182, 150)
_TROUSERS = (48, 50, 72)
_BIKE = (44, 44, 48)
DEBRIS_COLOR = (96, 78, 58)  # dirt debris on the road (ControlLoss)
_POLE = (72, 72, 78)

# Solid sizes of the static layout and the actors [m].
TALL_VEHICLE_HEIGHT = 2.0  # vans and trucks (at least this tall) get a taller body band
BUILDING_PLINTH = 0.4  # top of a building's plinth band
BUILDING_GROUND_FLOOR = 3.5  # top of the ground-floor band
CORNICE = 0.6  # the cornice band below a building's roof
CYCLIST_BANDS = (0.75, 1.45)  # tops of the bike and shirt bands (the head reaches the height)
PEDESTRIAN_BANDS = (0.08, 0.85, 1.5)  # tops of the shoes, trousers and shirt bands
DOWN_HALF_WIDTH = 0.25  # a knocked-down pedestrian lying on the ground
DOWN_HEIGHT = 0.35
CAR_LIKE_WORDS = ("car", "van", "truck", "vehicle")  # obstacle labels drawn as a car


class SolidRow(NamedTuple):
    """One solid, as gathered before :meth:`Solids.from_rows` stacks them (see :class:`Solids`)."""

    x: float
    y: float
    yaw: float
    half_length: float
    half_width: float
    height: float
    kind: int
    seg: int
    band_z: tuple[float, float, float]
    band_rgb: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    ident: int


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
    def from_rows(rows: list[SolidRow]) -> Solids:
        """Stack rows (an empty list gives no solids)."""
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
            self._line(img, line, Surface.CENTER_LINE, _CENTER_LINE_WIDTH)
        for dash in m.lane_dashes:
            self._line(img, dash, Surface.LANE_MARKING, _LANE_MARKING_WIDTH)
        self._fill(img, m.zebra, Surface.CROSSWALK)
        for line in m.stop_lines:
            self._line(img, line, Surface.STOP_LINE, _STOP_LINE_WIDTH)
        self._fill(img, [rect(*b) for b in town.buildings.footprints], Surface.BUILDING)
        self._fill(img, [rect(*c) for c in town.parked_cars.footprints], Surface.PARKED_CAR)
        poles = town.poles
        for px, py, r in zip(poles.x, poles.y, poles.radius, strict=True):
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
        parked = [
            _car_row(
                cx, cy, yaw, hl, hw, PARKED_CAR_HEIGHT, SolidKind.PARKED_CAR, PARKED_CAR_ID_BASE + k
            )
            for k, (cx, cy, hl, hw, yaw) in enumerate(town.parked_cars.rows)
        ]
        self.solids = Solids.concat(
            [_building_solids(town.buildings), _pole_solids(town.poles), Solids.from_rows(parked)]
        )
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


def _building_solids(b: Buildings) -> Solids:
    """Buildings: plinth, ground floor, facade (with windows, see the camera), cornice."""
    n = len(b)
    facade = _FACADES[np.arange(n) % len(_FACADES)]
    bands = [np.full(n, BUILDING_PLINTH), np.full(n, BUILDING_GROUND_FLOOR), b.height - CORNICE]
    return Solids(
        np.array(b.cx, np.float64),
        np.array(b.cy, np.float64),
        np.array(b.yaw, np.float64),
        np.array(b.half_length, np.float64),
        np.array(b.half_width, np.float64),
        np.array(b.height, np.float64),
        np.full(n, SolidKind.BUILDING, np.int8),
        np.full(n, SEG_OTHER, np.uint8),
        np.stack(bands, axis=1).reshape(-1, NUM_BANDS - 1),
        np.stack(
            [facade * 0.5, facade * 0.72, facade, np.minimum(facade * 1.15, 255)], axis=1
        ).reshape(-1, NUM_BANDS, 3),
        BUILDING_ID_BASE + np.arange(n, dtype=np.int64),
    )


def _pole_solids(p: Poles) -> Solids:
    """Poles: square prisms as wide as the pole, one colour."""
    n = len(p)
    r = np.array(p.radius, np.float64)
    return Solids(
        np.array(p.x, np.float64),
        np.array(p.y, np.float64),
        np.zeros(n),
        r,
        r.copy(),
        np.array(p.height, np.float64),
        np.full(n, SolidKind.POLE, np.int8),
        np.full(n, SEG_OTHER, np.uint8),
        np.zeros((n, NUM_BANDS - 1)),
        np.broadcast_to(np.asarray(_POLE, np.float64), (n, NUM_BANDS, 3)).copy(),
        POLE_ID_BASE + np.arange(n, dtype=np.int64),
    )


#: Static scenes kept per process: the training suite's seven towns and the held-out one. With
#: fewer, a run over the training suite evicts and rebuilds scenes, and the heap fragments: RSS
#: grew ~30 MB per pass over the seven towns with four kept (``benchmarks/soak.py``).
STATIC_SCENE_CACHE = 8


@lru_cache(maxsize=STATIC_SCENE_CACHE)
def get_static_scene(town: Town, ground_px_per_m: float = 8.0) -> StaticScene:
    """The (per-process cached) static scene of a town.

    The ground map is the largest part (one byte per cell: about 50 MB for ``town05-like`` at
    8 cells/m); :data:`STATIC_SCENE_CACHE` towns are kept.
    """
    return StaticScene(town, ground_px_per_m)


# --------------------------------------------------------------------------- dynamics
def _car_row(x, y, yaw, hl, hw, h, kind, ident) -> SolidRow:
    paint = _PAINTS[int(ident) % len(_PAINTS)]
    # Cars: tyres, body, windows, roof edge; vans and trucks have a taller body.
    if h < TALL_VEHICLE_HEIGHT:
        bands = (0.32, 0.55 * h, 0.9 * h)
    else:
        bands = (0.4, 0.46 * h, 0.73 * h)
    glass = np.asarray(_GLASS, float)
    tyres = np.asarray(_TYRES, float)
    return SolidRow(
        x, y, yaw, hl, hw, h, kind, SEG_OBJECT, bands, (tyres, paint, glass, paint), ident
    )


def _actor_rows(world: World) -> list[SolidRow]:
    """Solid rows of every vehicle, cyclist, pedestrian and obstacle (world frame)."""
    rows = [_vehicle_row(v) for v in world.traffic.vehicles]
    rows += [_pedestrian_row(p) for p in world.pedestrians.peds]
    rows += [_obstacle_row(ob) for ob in world.obstacles]
    rows += [_flat_prop_row(prop) for prop in world.flat_props]
    return rows


def _vehicle_row(v) -> SolidRow:
    """A car, van or truck (its paint from its id), or a cyclist (bike, shirt, skin)."""
    x, y = float(v.position[0]), float(v.position[1])
    hl, hw = 0.5 * v.LENGTH, 0.5 * v.WIDTH
    if v.kind != ActorKind.CYCLIST:
        return _car_row(x, y, v.heading, hl, hw, v.height, SolidKind.CAR, v.actor_id)
    shirt = _CLOTHES[v.actor_id % len(_CLOTHES)]
    skin = np.asarray(_SKIN, float)
    bands = (*CYCLIST_BANDS, v.height)
    colors = (np.asarray(_BIKE, float), shirt, skin, skin)
    return SolidRow(
        x, y, v.heading, hl, hw, v.height, SolidKind.CYCLIST, SEG_OBJECT, bands, colors, v.actor_id
    )


def _pedestrian_row(p) -> SolidRow:
    """A standing pedestrian (shoes, trousers, shirt, head), or one lying knocked down."""
    x, y = float(p.position[0]), float(p.position[1])
    shirt = _CLOTHES[p.actor_id % len(_CLOTHES)]
    if p.down_until > 0:
        # Knocked down: lying on the ground along its heading.
        return SolidRow(
            x,
            y,
            p.heading,
            0.5 * p.HEIGHT,
            DOWN_HALF_WIDTH,
            DOWN_HEIGHT,
            SolidKind.PEDESTRIAN_DOWN,
            SEG_OBJECT,
            (0.0, 0.0, 0.0),
            (shirt,) * 4,
            p.actor_id,
        )
    colors = (
        np.asarray(_SHOES, float),
        np.asarray(_TROUSERS, float),
        shirt,
        np.asarray(_SKIN, float),
    )
    return SolidRow(
        x,
        y,
        p.heading,
        0.5 * p.LENGTH,
        0.5 * p.WIDTH,
        p.height,
        SolidKind.PEDESTRIAN,
        SEG_OBJECT,
        PEDESTRIAN_BANDS,
        colors,
        p.actor_id,
    )


def _obstacle_row(ob: StaticObstacle) -> SolidRow:
    """A static obstacle: a car-like one (by its label) painted as a car, else striped bands."""
    x, y = float(ob.position[0]), float(ob.position[1])
    hl, hw, h = 0.5 * ob.LENGTH, 0.5 * ob.WIDTH, ob.height
    label = ob.label
    if any(word in label for word in CAR_LIKE_WORDS):
        return _car_row(x, y, ob.heading, hl, hw, h, SolidKind.OBSTACLE, ob.actor_id)
    bands = (h / 4, h / 2, 3 * h / 4)
    return SolidRow(
        x,
        y,
        ob.heading,
        hl,
        hw,
        h,
        SolidKind.OBSTACLE,
        SEG_OBJECT,
        bands,
        _obstacle_colors(label),
        ob.actor_id,
    )


def _flat_prop_row(prop) -> SolidRow:
    """A flat prop (debris): a low dark-brown slab, segmented as road clutter ("other", like
    the markings), lower than the LiDAR's ground split."""
    x, y = float(prop.position[0]), float(prop.position[1])
    h = prop.height
    dirt = np.array(DEBRIS_COLOR, float)
    return SolidRow(
        x,
        y,
        prop.heading,
        0.5 * prop.LENGTH,
        0.5 * prop.WIDTH,
        h,
        SolidKind.DEBRIS,
        SEG_OTHER,
        (h / 4, h / 2, 3 * h / 4),
        (dirt * 0.8, dirt, dirt * 0.9, dirt),
        prop.actor_id,
    )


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
        dynamic: Vehicles, cyclists, pedestrians, obstacles and flat props (world frame).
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
            self.world.signals.version,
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
