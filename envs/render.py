"""Top-down rendering with OpenCV (never pygame): the town map and ego-centred debug views.

:class:`MapRasterizer` draws a town's static layers once into a north-up image (ground,
sidewalks, parking strips, carriageway, lane markings, stop lines, crosswalks, buildings,
poles). :func:`render_topdown` crops an ego-centred view from it with one ``warpAffine`` and draws
the route, signal states and actors on top, so a frame costs a few milliseconds.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from pcsg_bench.core.atomic import atomic_write_bytes
from pcsg_bench.envs.road.frame import world_to_pixel
from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.road.town_model import ARM_DIRECTIONS, Town

if TYPE_CHECKING:
    from pcsg_bench.envs.road.routes import Route
    from pcsg_bench.envs.world import World

__all__ = [
    "COLORS",
    "LabelStyle",
    "MapRasterizer",
    "MarkingGeometry",
    "draw_label",
    "draw_route_map",
    "get_map",
    "marking_geometry",
    "render_debug",
    "render_debug_topdown",
    "render_topdown",
    "write_png",
]

# BGR colours.
#: Scenario marks on route maps, one per scenario name of the route (BGR).
SCENARIO_COLORS = (
    (0, 140, 255),
    (255, 80, 200),
    (40, 220, 255),
    (255, 200, 0),
    (0, 0, 220),
    (200, 255, 120),
    (160, 60, 255),
    (255, 255, 255),
)
COLORS = {
    "ground": (88, 122, 96),
    "sidewalk": (170, 170, 170),
    "parking": (120, 120, 120),
    "road": (70, 70, 70),
    "marking": (235, 235, 235),
    "center": (40, 200, 230),
    "building": (80, 95, 130),
    "pole": (30, 30, 30),
    "route": (255, 170, 60),
    "ego": (60, 220, 60),
    "vehicle": (220, 120, 40),
    "cyclist": (220, 200, 40),
    "pedestrian": (60, 60, 240),
    "pedestrian_down": (90, 90, 90),
    "stop_sign": (0, 0, 180),
    "obstacle": (160, 160, 200),
    "debris": (60, 90, 120),
    "parked": (140, 100, 60),
    RED: (40, 40, 230),
    YELLOW: (40, 210, 240),
    GREEN: (60, 200, 60),
}

_SHIFT = 3  # sub-pixel bits for cv2 drawing
_SCALE = 1 << _SHIFT

# Marking geometry [m].
DASH_LENGTH = 3.0  # dashed lines between lanes: dash, then gap
DASH_GAP = 6.0
ZEBRA_MARGIN = 0.3  # crosswalk stripes start this far inside the carriageway's edges
ZEBRA_PITCH = 1.0  # stripe to stripe
ZEBRA_STRIPE = 0.5  # stripe width
# Map drawing [m].
LANE_BAND_OVERLAP = 0.02  # lane bands are this much wider each side, so no seam shows
ARM_RECT_OVERLAP = 0.05  # junction arm rectangles reach this far past the stop lines
CENTER_LINE_WIDTH = 0.15
LANE_MARKING_WIDTH = 0.12
STOP_LINE_WIDTH = 0.4
# Top-down view [m].
STOP_LINE_VIEW_RADIUS = 50.0  # stop lines drawn around the ego
STOP_LINE_VIEW_WIDTH = 0.5
PEDESTRIAN_DOT_RADIUS = 0.4
# The env's debug view (``render()``): its top-down panel.
DEBUG_VIEW_SIZE = (480, 480)  # (height, width) [px]
DEBUG_VIEW_PX_PER_M = 5.0
# PNG files: zlib's best compression (smaller files, still fast for pictures of this size).
PNG_COMPRESSION = 9


def _pts(points: np.ndarray, origin: tuple[float, float], ppm: float, height: int) -> np.ndarray:
    return np.round(world_to_pixel(points, origin, ppm, height) * _SCALE).astype(np.int32)


def band(points: np.ndarray, half_width: float) -> np.ndarray:
    """Polygon of a polyline widened by ``half_width`` on both sides."""
    d = np.gradient(points, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return np.concatenate([points + half_width * n, (points - half_width * n)[::-1]])


def rect(cx: float, cy: float, half_l: float, half_w: float, yaw: float) -> np.ndarray:
    """Corners (4, 2) of an oriented rectangle."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w]])
    return np.stack(
        [cx + local[:, 0] * c - local[:, 1] * s, cy + local[:, 0] * s + local[:, 1] * c], axis=1
    )


def carriageway_polygons(town: Town) -> list[np.ndarray]:
    """Drivable-area polygons: every lane's band plus each junction's arm rectangles."""
    polys = []
    table = town.table
    for uid in range(len(town.lanes)):
        polys.append(band(table.polyline(uid), 0.5 * table.width[uid] + LANE_BAND_OVERLAP))
    for j in town.junctions:
        cx, cy = j.center
        for name, arm in j.arms.items():
            u = ARM_DIRECTIONS[name]
            along = j.r_stop + ARM_RECT_OVERLAP
            mid = (cx + u[0] * along / 2, cy + u[1] * along / 2)
            yaw = math.atan2(u[1], u[0])
            polys.append(rect(mid[0], mid[1], along / 2, arm.curb, yaw))
        polys.append(rect(cx, cy, j.half_x, j.half_y, 0.0))
    return polys


class MapRasterizer:
    """The static layers of a town drawn once into a north-up BGR image.

    Args:
        town: The town.
        px_per_m: Resolution [px/m].
    """

    def __init__(self, town: Town, px_per_m: float = 2.0) -> None:
        self.town = town
        self.ppm = float(px_per_m)
        x0, y0, x1, y1 = town.bounds
        self.origin = (x0, y0)
        self.width = math.ceil((x1 - x0) * self.ppm)
        self.height = math.ceil((y1 - y0) * self.ppm)
        self.image = self._draw()

    def to_px(self, points: np.ndarray) -> np.ndarray:
        """World points → fixed-point pixel coordinates for cv2 drawing."""
        return _pts(points, self.origin, self.ppm, self.height)

    def world_to_pixel(self, points: np.ndarray) -> np.ndarray:
        """World points → float pixel (col, row) in :attr:`image`."""
        return world_to_pixel(points, self.origin, self.ppm, self.height)

    def _fill(self, img: np.ndarray, polys: list[np.ndarray], color) -> None:
        # One call per polygon: cv2.fillPoly combines the contours of one call with the even-odd
        # rule, so overlapping polygons drawn together would cancel out.
        for p in polys:
            cv2.fillPoly(img, [self.to_px(p)], color, lineType=cv2.LINE_AA, shift=_SHIFT)

    def _draw(self) -> np.ndarray:
        town = self.town
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = COLORS["ground"]
        self._fill(img, town.sidewalks, COLORS["sidewalk"])
        self._fill(img, town.parking_strips, COLORS["parking"])
        self._fill(img, carriageway_polygons(town), COLORS["road"])
        self._draw_markings(img)
        self._fill(img, [rect(*b) for b in town.buildings.footprints], COLORS["building"])
        poles = town.poles
        for px, py, r in zip(poles.x, poles.y, poles.radius, strict=True):
            c = self.to_px(np.array([[px, py]]))[0]
            cv2.circle(
                img,
                tuple(int(v) for v in c),
                max(int(r * self.ppm * _SCALE), _SCALE),
                COLORS["pole"],
                -1,
                lineType=cv2.LINE_AA,
                shift=_SHIFT,
            )
        self._fill(img, [rect(*c) for c in town.parked_cars.footprints], COLORS["parked"])
        return img

    def _line(self, img, points: np.ndarray, color, width_m: float) -> None:
        thick = max(1, round(width_m * self.ppm))
        cv2.polylines(
            img, [self.to_px(points)], False, color, thick, lineType=cv2.LINE_AA, shift=_SHIFT
        )

    def _draw_markings(self, img: np.ndarray) -> None:
        m = marking_geometry(self.town)
        for line in m.center_lines:
            self._line(img, line, COLORS["center"], CENTER_LINE_WIDTH)
        for dash in m.lane_dashes:
            self._line(img, dash, COLORS["marking"], LANE_MARKING_WIDTH)
        for line in m.stop_lines:
            self._line(img, line, COLORS["marking"], STOP_LINE_WIDTH)
        self._fill(img, m.zebra, COLORS["marking"])


@dataclass(frozen=True)
class MarkingGeometry:
    """A town's road markings as world-frame geometry, shared by every rasteriser.

    Attributes:
        center_lines: One polyline per road (the yellow centre line).
        lane_dashes: Short polylines of the dashed lines between lanes of the same direction.
        stop_lines: One segment per junction arm.
        zebra: Crosswalk stripe polygons.
    """

    center_lines: tuple[np.ndarray, ...]
    lane_dashes: tuple[np.ndarray, ...]
    stop_lines: tuple[np.ndarray, ...]
    zebra: tuple[np.ndarray, ...]


def _dashes(
    points: np.ndarray, dash: float = DASH_LENGTH, gap: float = DASH_GAP
) -> list[np.ndarray]:
    """Cut a polyline into ``dash``-long pieces separated by ``gap`` [m]."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    out, d = [], 0.0
    while d < cum[-1]:
        s = np.linspace(d, min(d + dash, cum[-1]), 4)
        out.append(
            np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], axis=1)
        )
        d += dash + gap
    return out


@lru_cache(maxsize=16)
def marking_geometry(town: Town) -> MarkingGeometry:
    """The (per-process cached) marking geometry of a town."""
    table = town.table
    dashes: list[np.ndarray] = []
    for road in town.roads:
        for direction in (0, 1):
            for pos in range(road.n_lanes - 1):
                for uid in road.lanes[direction][pos]:
                    pts = table.polyline(uid)
                    d = np.gradient(pts, axis=0)
                    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
                    right = np.stack([d[:, 1], -d[:, 0]], axis=1)
                    dashes += _dashes(pts + right * 0.5 * table.width[uid])
    zebra = []
    for cw in town.crosswalks:
        poly = cw.polygon
        a, b = poly[0], poly[3]  # along the crossing direction
        across = b - a
        length = float(np.linalg.norm(across))
        u = across / max(length, 1e-9)
        depth = poly[1] - poly[0]
        for k in np.arange(ZEBRA_MARGIN, length - ZEBRA_MARGIN, ZEBRA_PITCH):
            p = a + u * k
            zebra.append(
                np.array([p, p + u * ZEBRA_STRIPE, p + u * ZEBRA_STRIPE + depth, p + depth])
            )
    stops = [arm.stop_line for j in town.junctions for arm in j.arms.values()]
    return MarkingGeometry(
        center_lines=tuple(road.centerline for road in town.roads),
        lane_dashes=tuple(dashes),
        stop_lines=tuple(stops),
        zebra=tuple(zebra),
    )


@lru_cache(maxsize=8)
def get_map(town: Town, px_per_m: float = 2.0) -> MapRasterizer:
    """The (per-process cached) map rasteriser of a town."""
    return MapRasterizer(town, px_per_m)


def render_topdown(
    world: World,
    route: Route | None = None,
    size: tuple[int, int] = (480, 480),
    px_per_m: float = 5.0,
    heading_up: bool = False,
) -> np.ndarray:
    """An ego-centred top-down debug view (BGR uint8, ``size`` = (height, width)).

    Args:
        world: The world (its ego is the view centre).
        route: Route to draw (dense path), if any.
        size: Output ``(height, width)`` [px].
        px_per_m: View resolution [px/m].
        heading_up: Rotate so the ego faces up (default: north up).
    """
    h, w = size
    m = get_map(world.town)
    ego = world.ego
    ex, ey = float(ego.position[0]), float(ego.position[1])
    scale = px_per_m / m.ppm
    cx, cy = m.world_to_pixel(np.array([ex, ey]))
    angle = math.degrees(ego.heading) - 90.0 if heading_up else 0.0
    M = cv2.getRotationMatrix2D((float(cx), float(cy)), -angle, scale)
    M[0, 2] += w / 2 - cx
    M[1, 2] += h / 2 - cy
    img = cv2.warpAffine(m.image, M, (w, h), flags=cv2.INTER_LINEAR, borderValue=COLORS["ground"])
    view = _View(m, M)
    if route is not None:
        near = np.hypot(route.dense[:, 0] - ex, route.dense[:, 1] - ey) < max(h, w) / px_per_m
        if near.any():
            cv2.polylines(
                img, [view.px(route.dense[near])], False, COLORS["route"], 2, cv2.LINE_AA, _SHIFT
            )
    _draw_stop_lines(img, view, world, px_per_m)
    _draw_actors(img, view, world, px_per_m)
    return img


@dataclass(frozen=True)
class _View:
    """World → view pixels (fixed point) of a top-down view.

    The map's pixel transform, then the view's affine crop ``M`` (2, 3).
    """

    map: MapRasterizer
    M: np.ndarray

    def px(self, points: np.ndarray) -> np.ndarray:
        p = self.map.world_to_pixel(points)
        q = p @ self.M[:, :2].T + self.M[:, 2]
        return np.round(q * _SCALE).astype(np.int32)


def _draw_stop_lines(img: np.ndarray, view: _View, world: World, px_per_m: float) -> None:
    """Stop lines near the ego in their signal's colour (stop signs dark red)."""
    ego = world.ego
    ex, ey = float(ego.position[0]), float(ego.position[1])
    t = world.time
    for j, name, arm in world.nearby_arms(ex, ey, STOP_LINE_VIEW_RADIUS):
        line = arm.stop_line
        if arm.signal_head is not None:
            color = COLORS[world.signals.state(j, name, t)]
        elif arm.stop_controlled:
            color = COLORS["stop_sign"]
        else:
            continue
        thick = max(2, int(STOP_LINE_VIEW_WIDTH * px_per_m))
        cv2.polylines(img, [view.px(line)], False, color, thick, cv2.LINE_AA, _SHIFT)


def _draw_actors(img: np.ndarray, view: _View, world: World, px_per_m: float) -> None:
    """Debris, vehicles, cyclists and obstacles as rectangles, pedestrians as dots, the ego on
    top."""
    polys, colors = [], []
    for prop in world.flat_props:
        polys.append(
            rect(
                prop.position[0],
                prop.position[1],
                0.5 * prop.LENGTH,
                0.5 * prop.WIDTH,
                prop.heading,
            )
        )
        colors.append(COLORS["debris"])
    for v in world.traffic.vehicles:
        polys.append(rect(v.position[0], v.position[1], v.half_length, 0.5 * v.WIDTH, v.heading))
        colors.append(COLORS["cyclist"] if v.kind == "cyclist" else COLORS["vehicle"])
    for ob in world.obstacles:
        polys.append(
            rect(ob.position[0], ob.position[1], 0.5 * ob.LENGTH, 0.5 * ob.WIDTH, ob.heading)
        )
        colors.append(COLORS["obstacle"])
    for poly, color in zip(polys, colors, strict=True):
        cv2.fillPoly(img, [view.px(poly)], color, cv2.LINE_AA, _SHIFT)
    for p in world.pedestrians.peds:
        c = view.px(np.array([p.position]))[0]
        color = COLORS["pedestrian_down"] if p.down_until > 0 else COLORS["pedestrian"]
        cv2.circle(
            img,
            (int(c[0]), int(c[1])),
            int(PEDESTRIAN_DOT_RADIUS * px_per_m * _SCALE),
            color,
            -1,
            cv2.LINE_AA,
            _SHIFT,
        )
    ego = world.ego
    ex, ey = float(ego.position[0]), float(ego.position[1])
    cv2.fillPoly(
        img,
        [view.px(rect(ex, ey, 0.5 * ego.LENGTH, 0.5 * ego.WIDTH, ego.heading))],
        COLORS["ego"],
        cv2.LINE_AA,
        _SHIFT,
    )


def render_debug_topdown(world: World, route: Route | None = None) -> np.ndarray:
    """The top-down panel of the env's debug view (BGR uint8): heading-up, ego-centred."""
    return render_topdown(
        world, route, size=DEBUG_VIEW_SIZE, px_per_m=DEBUG_VIEW_PX_PER_M, heading_up=True
    )


def render_debug(world: World, route: Route | None = None, sensors=None) -> np.ndarray:
    """The env's ``rgb_array`` frame (RGB uint8): top-down view, plus the sensors when present.

    Args:
        world: The world.
        route: The route to draw.
        sensors: The env's sensor suite (camera and BEV panels are added when given).
    """
    top = render_debug_topdown(world, route)
    frame = top
    if sensors is not None:
        frame = sensors.debug_panels(world, top)
    return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class LabelStyle:
    """How :func:`draw_label` draws text: a fill with an outline, readable on any map colour.

    Attributes:
        scale: Font scale (``cv2.FONT_HERSHEY_SIMPLEX``) when the text fits [1].
        color: Text colour (BGR).
        outline_color: Outline colour (BGR).
        outline: Outline width around the glyphs [px].
        margin: Space kept free between the text and the image's right edge [px].
    """

    scale: float = 0.6
    color: tuple[int, int, int] = (255, 255, 255)
    outline_color: tuple[int, int, int] = (0, 0, 0)
    outline: int = 1
    margin: int = 4


LABEL_FONT = cv2.FONT_HERSHEY_SIMPLEX
LABEL_FIT_TRIES = 3  # re-measure after shrinking: a font engine's ink may differ from its metrics
LABEL_FIT_SLACK = 0.97  # shrink a little more than the width ratio, so one try usually fits
# Antialiased 1 px strokes rarely cover a pixel fully: coverage above 1/LABEL_CONTRAST counts as
# full, so the glyphs' cores are the text colour itself (crisp, not grey) and edges stay smooth.
LABEL_CONTRAST = 1.5


@dataclass(frozen=True)
class _Ink:
    """A text's antialiased coverage, drawn on its own with room for the outline.

    Attributes:
        coverage: uint8 (H, W), 255 where the glyphs cover a pixel fully.
        baseline: Row of the baseline in ``coverage``.
        right: One past the last column with ink (the text starts at column ``pad``).
    """

    coverage: np.ndarray
    baseline: int
    right: int


def _ink(text: str, scale: float, pad: int) -> _Ink:
    """The coverage of ``text`` at ``scale``, with ``pad`` px free on every side."""
    (w, h), descent = cv2.getTextSize(text, LABEL_FONT, scale, 1)
    # Twice the metrics' room and more: what a font engine inks may exceed what it reports.
    coverage = np.zeros((2 * (h + descent) + 2 * pad, 2 * w + 2 * pad), np.uint8)
    cv2.putText(coverage, text, (pad, pad + h), LABEL_FONT, scale, 255, 1, cv2.LINE_AA)
    coverage = cv2.convertScaleAbs(coverage, alpha=LABEL_CONTRAST)  # saturates at 255
    cols = np.flatnonzero(coverage.any(axis=0))
    return _Ink(coverage, pad + h, int(cols[-1]) + 1 if cols.size else pad)


def _fitted_ink(text: str, style: LabelStyle, width: int, pad: int) -> _Ink:
    """The text's ink at the largest scale <= ``style.scale`` that is <= ``width`` px wide."""
    scale = style.scale
    for _ in range(LABEL_FIT_TRIES):
        ink = _ink(text, scale, pad)
        used = ink.right - pad + style.outline
        if used <= width:
            break
        # Ink width is close to proportional to the scale; a little less for the rounding.
        scale *= max(width, 1) / used * LABEL_FIT_SLACK
    return ink


def _disk(radius: int) -> np.ndarray:
    """A round dilation kernel reaching ``radius`` px, diagonals included (1: the full 3x3)."""
    yy, xx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    return (xx**2 + yy**2 <= (radius + 0.5) ** 2).astype(np.uint8)


def _paste(img: np.ndarray, alpha: np.ndarray, at: tuple[int, int], color) -> None:
    """Blend ``color`` into ``img`` with coverage ``alpha`` (uint8) placed at ``at`` (x, y)."""
    x, y = at
    h, w = alpha.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, img.shape[1]), min(y + h, img.shape[0])
    if x0 >= x1 or y0 >= y1:
        return
    a = alpha[y0 - y : y1 - y, x0 - x : x1 - x, None].astype(np.float32) / 255.0
    region = img[y0:y1, x0:x1]
    region[:] = np.round(region * (1.0 - a) + np.asarray(color, np.float32) * a).astype(np.uint8)


def draw_label(
    img: np.ndarray, text: str, org: tuple[int, int], style: LabelStyle | None = None
) -> None:
    """Draw ``text`` with its baseline starting at ``org`` (x, y), filled and outlined, in place.

    The outline is the text's own coverage dilated by ``style.outline`` px and blended under the
    fill, so it surrounds the glyphs exactly whatever the font engine: OpenCV 5 widens a thick
    ``putText`` (an outline drawn that way is wider than the text, and titles looked ghosted).
    A text wider than the image (less ``style.margin`` at each end) is shrunk to fit; a text
    that fits but would pass the right edge from ``org`` is moved left: none of it is cut off.

    Args:
        img: BGR uint8 image, drawn on in place.
        text: One line of text.
        org: Left end of the baseline [px], as for ``cv2.putText``.
        style: Colours and sizes (default :class:`LabelStyle`).
    """
    style = style or LabelStyle()
    pad = style.outline + 1
    x, y = int(org[0]), int(org[1])
    ink = _fitted_ink(text, style, img.shape[1] - min(x, style.margin) - style.margin, pad)
    # Column `pad` of the coverage lands on x; move left where the ink would pass the margin.
    left = min(x - pad, img.shape[1] - style.margin - style.outline - ink.right)
    at = (max(left, -pad), y - ink.baseline)
    _paste(img, cv2.dilate(ink.coverage, _disk(style.outline)), at, style.outline_color)
    _paste(img, ink.coverage, at, style.color)


def scenario_anchor(route: Route, spec: dict) -> tuple[float, float]:
    """World position a scenario is anchored at (its trigger, route point or junction entry)."""
    if "trigger" in spec:
        return float(spec["trigger"][0]), float(spec["trigger"][1])
    if "at" in spec:
        i = int(np.clip(np.searchsorted(route.dense_s, float(spec["at"])), 0, len(route.dense) - 1))
    else:
        i = route.junction_spans()[int(spec["junction"])][0]
    return float(route.dense[i, 0]), float(route.dense[i, 1])


def draw_route_map(
    route: Route, out_png: str | os.PathLike[str], px_per_m: float = 2.0, margin: float = 40.0
) -> np.ndarray:
    """Draw a route, its sparse goals and its scenarios on its town's map; writes a PNG.

    Returns:
        The BGR image written.
    """
    from pcsg_bench.envs.road.towns import get_town

    m = get_map(get_town(route.town), px_per_m)
    img = m.image.copy()
    cv2.polylines(img, [m.to_px(route.dense)], False, COLORS["route"], 3, cv2.LINE_AA, _SHIFT)
    for p in route.sparse:
        c = m.world_to_pixel(p).astype(int)
        cv2.circle(img, (int(c[0]), int(c[1])), 3, (255, 255, 255), -1, cv2.LINE_AA)
    for p, color in ((route.dense[0], (60, 200, 60)), (route.dense[-1], (40, 40, 230))):
        c = m.world_to_pixel(p).astype(int)
        cv2.circle(img, (int(c[0]), int(c[1])), 8, color, -1, cv2.LINE_AA)
    names = list(dict.fromkeys(spec["name"] for spec in route.scenarios))
    for spec in route.scenarios:
        c = m.world_to_pixel(np.array(scenario_anchor(route, spec))).astype(int)
        color = SCENARIO_COLORS[names.index(spec["name"]) % len(SCENARIO_COLORS)]
        cv2.circle(img, (int(c[0]), int(c[1])), 5, color, 2, cv2.LINE_AA)
    lo = m.world_to_pixel(route.dense.min(axis=0) - margin)
    hi = m.world_to_pixel(route.dense.max(axis=0) + margin)
    x0, x1 = int(max(lo[0], 0)), int(min(hi[0], img.shape[1]))
    y0, y1 = int(max(hi[1], 0)), int(min(lo[1], img.shape[0]))
    crop = img[y0:y1, x0:x1]
    title = f"{route.route_id}  {route.length:.0f} m, {len(route.junctions)} junctions"
    draw_label(crop, title, (8, 22))
    for k, name in enumerate(names):  # the legend: one colour per scenario name, with counts
        count = sum(spec["name"] == name for spec in route.scenarios)
        color = SCENARIO_COLORS[k % len(SCENARIO_COLORS)]
        y = 44 + 18 * k
        cv2.circle(crop, (14, y - 5), 5, color, 2, cv2.LINE_AA)
        draw_label(crop, f"{name} x{count}", (24, y))
    write_png(out_png, crop)
    return crop


def write_png(path: str | os.PathLike[str], image_bgr: np.ndarray) -> Path:
    """Write a BGR (or grey) uint8 image as a PNG, atomically (parent folders are created).

    Raises:
        OSError: The image cannot be encoded or the file written.
    """
    ok, data = cv2.imencode(".png", image_bgr, [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION])
    if not ok:
        raise OSError(f"could not encode {path} as a PNG")
    return atomic_write_bytes(path, data.tobytes())
