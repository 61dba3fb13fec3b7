"""The front RGB camera: a level pinhole camera rasterised in perspective with numpy/OpenCV.

Mount (after TransFuser's front camera): ``forward_offset`` = 1.3 m ahead of the ego's footprint
centre, ``height`` = 2.3 m above the ground, pitch 0 and roll 0 (level), looking along the ego's
heading; the field of view and resolution come from the sensor preset (``paper``: 400×300,
100° horizontal). Pixels are square; the principal point is the image centre, so the horizon is
the middle row. The focal length is ``f = (W/2) / tan(FOV/2)`` pixels.

Image coordinates: ``u`` to the right, ``v`` down, pixel ``(row, col)`` covers
``[col, col+1) × [row, row+1)``. A point at forward depth ``Z``, left offset ``Y`` and height
``z`` (camera frame) projects to ``u = cx - f·Y/Z``, ``v = cy - f·(z - height)/Z``
(:meth:`Camera.project`).

How a frame is drawn (a few milliseconds at ``paper`` on one core):

1. **Sky and ground.** Rows above the horizon get a fixed sky gradient. Below it, one
   ``cv2.warpPerspective`` (nearest neighbour) maps the town's ground map of surface codes
   (:class:`~pcsg_bench.envs.sensors.scene.GroundMap`: road, lane markings, centre line, stop
   lines, crosswalks, sidewalks, parking strips, verges) through the ground-plane homography;
   a colour table turns the codes into RGB and a class table into ``seg_front``.
2. **Solids** (buildings, poles, parked cars, vehicles, cyclists, pedestrians, obstacles; all
   vertical prisms standing on the ground). Because the camera is level, every image column is a
   vertical plane: one 2-D ray per column is intersected with every footprint in view
   (:func:`~pcsg_bench.envs.sensors.scene.cast_footprints`). Sorted near to far, solid *k* covers
   the rows from its top (its roof's far edge when it is lower than the camera) down to its
   ground contact, and a farther solid can only show *above* the running minimum of the nearer
   solids' tops. That gives exact per-column occlusion, without a z-buffer; near-plane clipping is
   the ray's entry clamped to ``near``. Sides are shaded by their orientation to a fixed sun,
   split into three colour bands (car body / windows / roof edge, legs / torso / head, ...).
3. **Fixtures** (traffic-light heads with the lit lamp in the current signal colour, mast arms,
   stop-sign plates as red octagons): small 3-D polygons clipped at the near plane, drawn far to
   near with ``cv2.fillConvexPoly`` and masked per column by the solids nearer than them.

The segmentation (``seg_front``) is produced in the same pass from the same buffers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from pcsg_bench.envs.sensors.scene import (
    ARM_THICKNESS,
    HEAD_DEPTH,
    HEAD_HEIGHT,
    HEAD_WIDTH,
    LAMP_RADIUS,
    LAMP_SPACING,
    SEG_OTHER,
    STOP_PLATE_RADIUS,
    SceneFrame,
    SolidKind,
    Solids,
    StaticScene,
    Surface,
    cast_footprints,
)
from pcsg_bench.envs.signals import GREEN, RED, YELLOW

__all__ = ["Camera", "CameraConfig", "CameraFrame"]

_SHIFT = 4  # sub-pixel bits for cv2 drawing
_SCALE = 1 << _SHIFT
_SUN_AZIMUTH = math.radians(-50.0)  # the sun's direction in the world frame (south-east)
_ROOF_SHADE = 1.08
_LAMP_ON = {RED: (255, 38, 30), YELLOW: (255, 200, 0), GREEN: (40, 235, 90)}
_LAMP_OFF = (58, 56, 50)
_HOUSING = (30, 32, 30)
_ARM = (78, 78, 84)
_SIGN_RED = (200, 18, 22)
_SIGN_WHITE = (238, 238, 238)
_SIGN_BACK = (150, 150, 154)
_BAR = ((-1, 1), (1, 1), (1, -1), (-1, -1))


@dataclass(frozen=True)
class CameraConfig:
    """Mount and drawing limits of the front camera (image size and FOV come from the preset).

    Attributes:
        forward_offset: Mount ahead of the ego's footprint centre [m] (TransFuser: 1.3).
        height: Mount height above the ground [m] (TransFuser: 2.3).
        near: Near clipping distance (forward depth) [m].
        max_range: Solids farther than this are not drawn [m].
        pole_range: Poles (thinner than a pixel beyond it) farther than this are not drawn [m].
        fixture_range: Signal heads and stop signs farther than this are not drawn [m].
        max_layers: Nearest solids considered per image column [-].
    """

    forward_offset: float = 1.3
    height: float = 2.3
    near: float = 0.1
    max_range: float = 150.0
    pole_range: float = 60.0
    fixture_range: float = 80.0
    max_layers: int = 16

    def __post_init__(self) -> None:
        if not 0.3 <= self.height <= 10.0:
            raise ValueError(f"CameraConfig.height must be in [0.3, 10] m, got {self.height}")
        if not 0.0 < self.near < 5.0:
            raise ValueError(f"CameraConfig.near must be in (0, 5) m, got {self.near}")
        for name in ("max_range", "pole_range", "fixture_range"):
            if getattr(self, name) <= self.near:
                raise ValueError(f"CameraConfig.{name} must exceed near ({self.near} m)")
        if self.max_layers < 1:
            raise ValueError("CameraConfig.max_layers must be >= 1")


# Index image layout: codes below 256 are ground surfaces (GroundMap codes) and sky rows
# (SKY_BASE + level); 256 + k is entry k of the frame's solid palette.
SKY_BASE = 128
SKY_LEVELS = 128
SOLID_BASE = 256


@dataclass
class CameraFrame:
    """One rendered camera frame and the buffers its segmentation is derived from.

    Attributes:
        rgb: The image (H, W, 3) uint8, RGB.
    """

    rgb: np.ndarray
    _index: np.ndarray  # (H, W) int32 palette index of every pixel (see SKY_BASE, SOLID_BASE)
    _classes: np.ndarray  # class of every palette index
    _fixtures: np.ndarray  # (H, W) bool: pixels drawn by fixtures (class "other")

    def segmentation(self) -> np.ndarray:
        """``seg_front`` (H, W) uint8, pixel-aligned with :attr:`rgb` (DESIGN.md classes)."""
        seg = np.take(self._classes, self._index)
        seg[self._fixtures] = SEG_OTHER
        return seg


class Camera:
    """Pinhole front camera (see the module docstring for the model and the drawing).

    Args:
        width: Image width [px].
        height: Image height [px].
        fov_deg: Horizontal field of view [deg].
        config: Mount and limits.
    """

    def __init__(
        self, width: int, height: int, fov_deg: float, config: CameraConfig | None = None
    ) -> None:
        if width <= 0 or height <= 0:
            raise ValueError(f"camera size must be positive, got {width}x{height}")
        if not 10.0 <= fov_deg <= 170.0:
            raise ValueError(f"camera fov_deg must be in [10, 170], got {fov_deg}")
        self.config = config or CameraConfig()
        self.width = int(width)
        self.height = int(height)
        self.fov_deg = float(fov_deg)
        self.f = 0.5 * self.width / math.tan(math.radians(self.fov_deg) / 2.0)
        self.cx = 0.5 * self.width
        self.cy = 0.5 * self.height
        # First row whose centre lies below the horizon.
        self.r0 = math.floor(self.cy - 0.5) + 1
        u = np.arange(self.width) + 0.5
        # Column rays in the camera frame with unit forward component: t = forward depth.
        self._dirs = np.stack([np.ones(self.width), -(u - self.cx) / self.f], axis=1)
        half = math.radians(self.fov_deg) / 2.0
        self._sin_half, self._cos_half = math.sin(half), math.cos(half)
        self._sky, self._sky_rgb = self._sky_codes()
        self._ground_palettes: dict = {}
        self._rows = np.arange(self.height)

    @property
    def intrinsics(self) -> np.ndarray:
        """3x3 intrinsic matrix K (pixel coordinates with pixel centres at +0.5)."""
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    def mount(self, rear_axle_offset: float) -> tuple[float, float, float]:
        """Camera position in the ego frame (x, y, z) [m] for a rear-axle offset."""
        return (rear_axle_offset + self.config.forward_offset, 0.0, self.config.height)

    def project(self, points_ego: np.ndarray, rear_axle_offset: float) -> np.ndarray:
        """Project ego-frame points (n, 3) to (n, 3) ``(u, v, forward depth)``."""
        p = np.asarray(points_ego, dtype=np.float64).reshape(-1, 3)
        xc, _, zc = self.mount(rear_axle_offset)
        depth = p[:, 0] - xc
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.cx - self.f * p[:, 1] / depth
            v = self.cy - self.f * (p[:, 2] - zc) / depth
        return np.stack([u, v, depth], axis=1)

    def _sky_codes(self) -> np.ndarray:
        """Palette codes of the sky rows (H above the horizon, W) and the sky's RGB levels."""
        t = (np.arange(self.r0) + 0.5) / max(self.r0, 1)
        level = np.minimum((t * SKY_LEVELS).astype(np.int64), SKY_LEVELS - 1)
        codes = np.repeat((SKY_BASE + level)[:, None], self.width, axis=1).astype(np.intp)
        top = np.array((96, 148, 214), np.float64)
        horizon = np.array((196, 214, 232), np.float64)
        g = ((np.arange(SKY_LEVELS) + 0.5) / SKY_LEVELS)[:, None] ** 0.7
        return codes, np.round(top * (1 - g) + horizon * g).astype(np.uint8)

    def _static_palette(self, ground) -> tuple[np.ndarray, np.ndarray]:
        """RGBA (packed uint32) and class of the 256 ground and sky codes (cached per map)."""
        cached = self._ground_palettes.get(id(ground))
        if cached is not None and cached[0] is ground:
            return cached[1], cached[2]
        rgb = ground.colors.copy()
        cls = ground.front_class.copy()
        rgb[SKY_BASE : SKY_BASE + SKY_LEVELS] = self._sky_rgb
        cls[SKY_BASE : SKY_BASE + SKY_LEVELS] = SEG_OTHER
        self._ground_palettes = {id(ground): (ground, _pack(rgb), cls)}
        return _pack(rgb), cls

    # ------------------------------------------------------------------------ render
    def render(self, frame: SceneFrame, static: StaticScene, local: Solids) -> CameraFrame:
        """Render one frame.

        Args:
            frame: The step's scene (ego pose, time, world for signal states).
            static: The town's static scene (ground map, fixtures).
            local: Every solid (static and dynamic) in the ego frame.

        Returns:
            The frame; :meth:`CameraFrame.segmentation` gives ``seg_front``.
        """
        W, H, r0 = self.width, self.height, self.r0
        xc, _, zc = self.mount(frame.rear_axle_offset)
        ground = static.ground

        # 1. Sky and ground plane.
        M = ground.world_to_index_matrix() @ self._ground_homography(frame, xc)
        codes = cv2.warpPerspective(
            ground.index,
            M,
            (W, H - r0),
            flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=int(Surface.GRASS),
        )
        index = np.empty((H, W), np.intp)
        # 2. Solids, exact per-column occlusion: their labels are >= SOLID_BASE, so one maximum
        # merges them over the ground and sky codes.
        solids = self._cull(local, xc)
        runs, solid_rgb, solid_class, zs, tops = self._solids(solids, frame, xc, zc)
        np.maximum(runs[r0:], codes, out=index[r0:])
        index[:r0] = np.maximum(runs[:r0], self._sky)
        static_rgb, static_class = self._static_palette(ground)
        palette = np.concatenate([static_rgb, solid_rgb])
        classes = np.concatenate([static_class, solid_class])
        rgba = np.take(palette, index)
        rgb = cv2.cvtColor(rgba.view(np.uint8).reshape(H, W, 4), cv2.COLOR_RGBA2RGB)

        # 3. Fixtures, far to near, masked by nearer solids.
        fixtures = np.zeros((H, W), bool)
        self._fixtures(rgb, fixtures, frame, static, xc, zc, zs, tops)
        return CameraFrame(rgb, index, classes, fixtures)

    def _ground_homography(self, frame: SceneFrame, xc: float) -> np.ndarray:
        """3x3 map from ground-row image index coordinates (x, y) to world (x, y, 1)·w."""
        f, zc = self.f, self.config.height
        C = np.array([[1.0, 0.0, 0.5 - self.cx], [0.0, 1.0, self.r0 + 0.5 - self.cy], [0, 0, 1.0]])
        # (a, b) = offsets from the principal point; ground point X = xc + f·zc/b, Y = -a·zc/b.
        B = np.array([[0.0, xc, f * zc], [-zc, 0.0, 0.0], [0.0, 1.0, 0.0]])
        c, s = math.cos(frame.yaw), math.sin(frame.yaw)
        ox, oy = frame.origin
        T = np.array([[c, -s, ox], [s, c, oy], [0.0, 0.0, 1.0]])
        return T @ B @ C

    def _cull(self, local: Solids, xc: float) -> Solids:
        cfg = self.config
        X = local.x - xc
        Y = local.y
        R = local.radius
        rng = np.where(local.kind == SolidKind.POLE, cfg.pole_range, cfg.max_range)
        keep = (
            (X + R > cfg.near)
            & (X * self._sin_half - Y * self._cos_half > -R)
            & (X * self._sin_half + Y * self._cos_half > -R)
            & (np.hypot(X, Y) - R < rng)
        )
        return local.take(np.flatnonzero(keep))

    def _solids(self, solids: Solids, frame: SceneFrame, xc: float, zc: float):
        """Per-column runs of every visible solid side and roof, painted into a label image."""
        cfg = self.config
        W, H = self.width, self.height
        f, cy = self.f, self.cy
        n = len(solids)
        if n == 0:
            empty = np.zeros((W, 0))
            return (
                np.zeros((H, W), np.intp),
                np.zeros(0, "<u4"),
                np.zeros(0, np.uint8),
                empty,
                empty,
            )
        hits = cast_footprints((xc, 0.0), self._dirs, solids, cfg.max_range)
        t_in = np.maximum(hits.t_in, cfg.near)
        t_in[hits.t_out <= cfg.near] = np.inf
        # Only as many layers as the busiest column needs (usually a handful).
        K = int(min(np.isfinite(t_in).sum(axis=1).max(), cfg.max_layers))
        if K == 0:
            empty = np.zeros((W, 0))
            return (
                np.zeros((H, W), np.intp),
                np.zeros(0, "<u4"),
                np.zeros(0, np.uint8),
                empty,
                empty,
            )
        if n > K:
            part = np.argpartition(t_in, K - 1, axis=1)[:, :K]
            zk = np.take_along_axis(t_in, part, axis=1)
            order = np.argsort(zk, axis=1)
            idx = np.take_along_axis(part, order, axis=1)
        else:
            idx = np.argsort(t_in, axis=1)
        flat_idx = idx + (np.arange(W) * n)[:, None]
        zs = t_in.ravel()[flat_idx]  # (W, K) entry depths, ascending
        hit = np.isfinite(zs)
        zout = np.where(hit, hits.t_out.ravel()[flat_idx], np.inf)
        face = hits.face.ravel()[flat_idx]
        h = solids.height[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_in = np.where(hit, 1.0 / zs, 0.0)
            inv_out = np.where(hit, 1.0 / zout, 0.0)
        fz = f * inv_in
        bottom = cy + zc * fz
        face_top = cy - (h - zc) * fz
        # A solid lower than the camera also shows its roof, up to the roof's far edge.
        top = np.where(h < zc, cy - f * (h - zc) * inv_out, face_top)
        run_min = np.minimum.accumulate(top, axis=1)
        prev_min = np.empty_like(run_min)
        prev_min[:, 0] = np.inf
        prev_min[:, 1:] = run_min[:, :-1]
        vis_end = np.minimum(bottom, prev_min)
        # Integer rows: row r is covered when its centre r + 0.5 lies in [start, end). Rounding
        # is monotone, so the sub-run bounds can be combined after rounding.
        bounds = np.stack(
            [
                top,
                face_top,
                cy - (solids.band_z[idx, 1] - zc) * fz,
                cy - (solids.band_z[idx, 0] - zc) * fz,
                vis_end,
            ]
        )
        np.subtract(bounds, 0.5, out=bounds)
        np.ceil(bounds, out=bounds)
        np.clip(bounds, 0, H, out=bounds)
        r_top, r_face, r2, r1, r_end = bounds.astype(np.intp)
        # Sub-runs: roof, top band (2), middle band (1), bottom band (0). Empty ones get
        # end = start, so their +label and -label cancel (misses are empty: all bounds = cy).
        starts = np.stack([r_top, r_face, np.maximum(r2, r_face), np.maximum(r1, r_face)])
        ends = np.stack(
            [np.minimum(r_face, r_end), np.minimum(r2, r_end), np.minimum(r1, r_end), r_end]
        )
        np.maximum(ends, starts, out=ends)
        base = SOLID_BASE + idx * 13
        fb = base + face * 3
        labs = np.stack([base + 12, fb + 2, fb + 1, fb]).astype(np.float64)
        cols = np.arange(W)[:, None]
        flat = np.concatenate([(starts * W + cols).ravel(), (ends * W + cols).ravel()])
        weights = np.concatenate([labs.ravel(), -labs.ravel()])
        diff = np.bincount(flat, weights=weights, minlength=(H + 1) * W).astype(np.intp)
        # Runs of one column are disjoint: the running sum is the label inside a run, else 0.
        runs = np.cumsum(diff.reshape(H + 1, W)[:H], axis=0)
        solid_rgb, solid_class = self._palette(solids, frame)
        return runs, solid_rgb, solid_class, zs, run_min

    @staticmethod
    def _palette(solids: Solids, frame: SceneFrame) -> tuple[np.ndarray, np.ndarray]:
        """RGB and class of every (solid, side, band) and roof label."""
        n = len(solids)
        yaw = solids.yaw + frame.yaw  # world yaw of each footprint
        normals = yaw[:, None] + np.array([0.0, math.pi, 0.5 * math.pi, -0.5 * math.pi])
        shade = 0.62 + 0.38 * np.maximum(0.0, np.cos(normals - _SUN_AZIMUTH))  # (n, 4)
        sides = solids.band_rgb[:, None, :, :] * shade[:, :, None, None]  # (n, 4, 3, 3)
        roof = solids.band_rgb[:, 2, :] * _ROOF_SHADE
        pal = np.empty((n, 13, 3))
        pal[:, :12] = sides.reshape(n, 12, 3)
        pal[:, 12] = roof
        solid_rgb = _pack(np.clip(pal.reshape(-1, 3), 0, 255).astype(np.uint8))
        solid_class = np.repeat(solids.seg, 13)
        return solid_rgb, solid_class

    # ---------------------------------------------------------------------- fixtures
    def _fixtures(self, rgb, mask, frame, static, xc, zc, zs, tops) -> None:
        """Draw signal heads (with the lit lamp), mast arms and stop-sign plates."""
        cfg = self.config
        items: list[tuple[float, list]] = []
        c, s = math.cos(frame.yaw), math.sin(frame.yaw)
        ox, oy = frame.origin
        cam = np.array([xc, 0.0, zc])

        def to_ego(x: float, y: float) -> tuple[float, float]:
            dx, dy = x - ox, y - oy
            return dx * c + dy * s, -dx * s + dy * c

        def rot(vx: float, vy: float) -> np.ndarray:
            return np.array([vx * c + vy * s, -vx * s + vy * c])

        def visible(x: float, y: float, margin: float) -> bool:
            X = x - xc
            return (
                X > cfg.near - margin
                and X - margin < cfg.fixture_range
                and X * self._sin_half - abs(y) * self._cos_half > -margin
            )

        world = frame.world
        if len(static.signal_xy):
            d2 = (static.signal_xy[:, 0] - ox) ** 2 + (static.signal_xy[:, 1] - oy) ** 2
            for k in np.flatnonzero(d2 < (cfg.fixture_range + 15.0) ** 2):
                sig = static.signals[k]
                hx, hy = to_ego(sig.head[0], sig.head[1])
                px, py = to_ego(*sig.pole)
                if not (visible(hx, hy, 2.0) or visible(px, py, 2.0)):
                    continue
                state = world.signals.state(sig.junction, sig.arm, frame.time)
                polys = self._signal_polys(
                    np.array([hx, hy, sig.head[2]]),
                    rot(*sig.facing),
                    np.array([px, py]),
                    state,
                    cam,
                )
                items.append((hx - xc, polys))
        if len(static.stop_xy):
            d2 = (static.stop_xy[:, 0] - ox) ** 2 + (static.stop_xy[:, 1] - oy) ** 2
            for k in np.flatnonzero(d2 < (cfg.fixture_range + 5.0) ** 2):
                sign = static.stop_signs[k]
                sx, sy = to_ego(sign.center[0], sign.center[1])
                if not visible(sx, sy, 1.0):
                    continue
                polys = self._stop_polys(np.array([sx, sy, sign.center[2]]), rot(*sign.facing), cam)
                items.append((sx - xc, polys))
        items.sort(key=lambda it: -it[0])
        for depth, polys in items:
            self._draw_fixture(rgb, mask, polys, depth, xc, zc, zs, tops)

    @staticmethod
    def _box_faces(center: np.ndarray, ax: np.ndarray, ay: np.ndarray, half: tuple, color, cam):
        """Visible faces of a box: centre (3,), horizontal unit axes ax, ay (2,), half sizes."""
        a, b, hz = half
        ex = np.array([ax[0], ax[1], 0.0]) * a
        ey = np.array([ay[0], ay[1], 0.0]) * b
        ez = np.array([0.0, 0.0, hz])
        out = []
        for n_vec, u_vec, v_vec in (
            (ex, ey, ez),
            (-ex, ey, ez),
            (ey, ex, ez),
            (-ey, ex, ez),
            (ez, ex, ey),
            (-ez, ex, ey),
        ):
            fc = center + n_vec
            if np.dot(cam - fc, n_vec) <= 0:
                continue  # back face
            quad = np.array(
                [fc + u_vec + v_vec, fc - u_vec + v_vec, fc - u_vec - v_vec, fc + u_vec - v_vec]
            )
            norm = n_vec / max(np.linalg.norm(n_vec), 1e-9)
            shade = 0.7 + 0.3 * max(0.0, norm[2]) + 0.15 * norm[0]
            out.append(("poly", quad, tuple(min(255, int(ch * shade)) for ch in color)))
        return out

    def _signal_polys(self, head, facing, pole, state, cam) -> list:
        side = np.array([-facing[1], facing[0]])
        polys = []
        # Mast arm from the pole top to the head.
        top_z = head[2] + 0.5 * HEAD_HEIGHT + 0.12
        d = head[:2] - pole
        length = float(np.hypot(*d))
        if length > 0.05:
            ax = d / length
            mid = np.array([*(pole + 0.5 * d), top_z])
            polys += self._box_faces(
                mid,
                ax,
                np.array([-ax[1], ax[0]]),
                (0.5 * length + 0.1, 0.5 * ARM_THICKNESS, 0.5 * ARM_THICKNESS),
                _ARM,
                cam,
            )
        polys += self._box_faces(
            head,
            facing,
            side,
            (0.5 * HEAD_DEPTH, 0.5 * HEAD_WIDTH, 0.5 * HEAD_HEIGHT),
            _HOUSING,
            cam,
        )
        front = head + np.array([facing[0], facing[1], 0.0]) * (0.5 * HEAD_DEPTH + 0.01)
        if np.dot(cam - front, np.array([facing[0], facing[1], 0.0])) > 0:
            for lamp_state, dz in ((RED, LAMP_SPACING), (YELLOW, 0.0), (GREEN, -LAMP_SPACING)):
                color = _LAMP_ON[lamp_state] if state == lamp_state else _LAMP_OFF
                polys.append(("disc", front + np.array([0.0, 0.0, dz]), color, LAMP_RADIUS))
        return polys

    def _stop_polys(self, center, facing, cam) -> list:
        side = np.array([-facing[1], facing[0], 0.0])
        up = np.array([0.0, 0.0, 1.0])
        normal = np.array([facing[0], facing[1], 0.0])
        ang = math.pi / 8 + np.arange(8) * math.pi / 4

        def octagon(r: float, offset: float) -> np.ndarray:
            return (
                center[None, :]
                + normal[None, :] * offset
                + side[None, :] * (r * np.cos(ang))[:, None]
                + up[None, :] * (r * np.sin(ang))[:, None]
            )

        if np.dot(cam - center, normal) > 0:
            # A white bar hints at the lettering.
            bx, bz = 0.5 * STOP_PLATE_RADIUS, 0.12 * STOP_PLATE_RADIUS
            bar = np.array(
                [center + normal * 0.01 + side * sx * bx + up * sz * bz for sx, sz in _BAR]
            )
            return [
                ("poly", octagon(STOP_PLATE_RADIUS, 0.0), _SIGN_WHITE),
                ("poly", octagon(0.86 * STOP_PLATE_RADIUS, 0.005), _SIGN_RED),
                ("poly", bar, _SIGN_WHITE),
            ]
        return [("poly", octagon(STOP_PLATE_RADIUS, 0.0), _SIGN_BACK)]

    def _draw_fixture(self, rgb, mask, polys, depth, xc, zc, zs, tops) -> None:
        """Rasterise one fixture's polygons, keeping the pixels no nearer solid covers."""
        near = self.config.near
        f, cx, cy = self.f, self.cx, self.cy
        W, H = self.width, self.height
        shapes = []
        for item in polys:
            if item[0] == "poly":
                pts = _clip_near(item[1] - np.array([xc, 0.0, 0.0]), near)
                if pts is None:
                    continue
                uv = np.stack(
                    [cx - f * pts[:, 1] / pts[:, 0], cy - f * (pts[:, 2] - zc) / pts[:, 0]], axis=1
                )
                shapes.append(("poly", uv, item[2]))
            else:
                p = item[1] - np.array([xc, 0.0, 0.0])
                if p[0] <= near:
                    continue
                uv = np.array([[cx - f * p[1] / p[0], cy - f * (p[2] - zc) / p[0]]])
                r = max(1.0, f * item[3] / p[0])
                shapes.append(("disc", uv, item[2], r))
        if not shapes:
            return
        allpts = np.concatenate([s[1] for s in shapes])
        pad = max((s[3] for s in shapes if s[0] == "disc"), default=0.0) + 1.0
        x0 = max(math.floor(allpts[:, 0].min() - pad), 0)
        x1 = min(math.ceil(allpts[:, 0].max() + pad) + 1, W)
        y0 = max(math.floor(allpts[:, 1].min() - pad), 0)
        y1 = min(math.ceil(allpts[:, 1].max() + pad) + 1, H)
        if x0 >= x1 or y0 >= y1:
            return
        patch = np.zeros((y1 - y0, x1 - x0), np.uint8)
        colors = np.zeros((len(shapes) + 1, 3), np.uint8)
        for k, shape in enumerate(shapes, start=1):
            colors[k] = shape[2]
            pts = np.round((shape[1] - np.array([x0 + 0.5, y0 + 0.5])) * _SCALE).astype(np.int32)
            if shape[0] == "poly":
                cv2.fillConvexPoly(patch, pts, k, cv2.LINE_8, _SHIFT)
            else:
                cv2.circle(
                    patch,
                    (int(pts[0, 0]), int(pts[0, 1])),
                    round((shape[3] - 0.5) * _SCALE),
                    k,
                    -1,
                    cv2.LINE_8,
                    _SHIFT,
                )
        # Rows a nearer solid leaves free in each column of the patch.
        cols = np.arange(x0, x1)
        if zs.shape[1]:
            j = (zs[cols] < depth).sum(axis=1)
            lim = np.where(j > 0, tops[cols, np.maximum(j - 1, 0)], np.inf)
            lim_rows = np.ceil(np.minimum(lim, H + 1.0) - 0.5)
        else:
            lim_rows = np.full(len(cols), H + 1.0)
        rows = np.arange(y0, y1)[:, None]
        sel = (patch > 0) & (rows < lim_rows[None, :])
        if not sel.any():
            return
        sub = rgb[y0:y1, x0:x1]
        sub[sel] = colors[patch[sel]]
        mask[y0:y1, x0:x1] |= sel


def _pack(rgb: np.ndarray) -> np.ndarray:
    """Pack (n, 3) uint8 RGB into uint32 whose little-endian bytes read R, G, B, 255."""
    rgb = rgb.astype(np.uint32)
    packed = rgb[:, 0] | (rgb[:, 1] << 8) | (rgb[:, 2] << 16) | np.uint32(255 << 24)
    return packed.astype("<u4")


def _clip_near(pts: np.ndarray, near: float) -> np.ndarray | None:
    """Sutherland-Hodgman clip of a planar polygon (n, 3) (camera frame) against x >= near."""
    inside = pts[:, 0] >= near
    if inside.all():
        return pts
    if not inside.any():
        return None
    out = []
    n = len(pts)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        pin, qin = p[0] >= near, q[0] >= near
        if pin:
            out.append(p)
        if pin != qin:
            t = (near - p[0]) / (q[0] - p[0])
            out.append(p + t * (q - p))
    return np.array(out) if len(out) >= 3 else None
