"""The street fixtures the camera draws, as a mesh: signal heads (housing, three lamps, mast arm)
and stop-sign plates (white rim, red octagon, a white bar for the lettering, grey back).

:class:`FixtureMesh` turns a static scene's :class:`~pcsg_bench.envs.sensors.scene.SignalFixture`
and :class:`~pcsg_bench.envs.sensors.scene.StopSignFixture` entries into world-frame polygons
(up to 8 vertices each, sun-shaded) and lamp discs, once per town; the camera culls, projects and
draws them per frame.
"""

from __future__ import annotations

import math

import numpy as np

from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.sensors.scene import (
    ARM_THICKNESS,
    HEAD_DEPTH,
    HEAD_HEIGHT,
    HEAD_WIDTH,
    LAMP_SPACING,
    MIN_ARM_LENGTH,
    STOP_PLATE_RADIUS,
    SUN_AZIMUTH,
    SignalFixture,
    StaticScene,
    StopSignFixture,
)

__all__ = ["FixtureMesh"]

# RGB colours.
_HOUSING = (30, 32, 30)
_ARM = (78, 78, 84)
_SIGN_RED = (200, 18, 22)
_SIGN_WHITE = (238, 238, 238)
_SIGN_BACK = (150, 150, 154)
# Box shading: base + up * (upward faces) + sun * cos(face azimuth - sun azimuth) (side faces).
_BOX_SHADE = 0.7
_BOX_SHADE_UP = 0.3
_BOX_SHADE_SUN = 0.15
_BAR = ((-1, 1), (1, 1), (1, -1), (-1, -1))  # corners of the stop sign's bar
# Geometry [m] (the head, lamp and plate sizes are in the scene module, shared with the labels).
_ARM_ABOVE_HEAD = 0.12  # mast arm's axis above the head's top
_ARM_OVERHANG = 0.1  # mast arm beyond the head's centre and the pole's axis
_LAMP_PROUD = 0.01  # lamp discs in front of the housing
_SIGNAL_CULL_MARGIN = 1.5  # bounding sphere of a signal beyond half its mast arm
_STOP_CULL_MARGIN = 0.2  # bounding sphere of a stop plate beyond its circumradius
_SIGN_RED_RATIO = 0.86  # red octagon inside the white rim, relative to the plate
_SIGN_RED_OFFSET = 0.005  # red octagon in front of the white plate
_SIGN_BACK_OFFSET = -0.005  # grey back behind it
_BAR_OFFSET = 0.01  # white bar in front of the plate
_BAR_HALF_LENGTH = 0.5  # white bar half sizes, relative to the plate's circumradius
_BAR_HALF_HEIGHT = 0.12
_OCTAGON_ANGLES = math.pi / 8 + np.arange(8) * math.pi / 4


class FixtureMesh:
    """The polygons of a town's fixtures in the world frame, built once per static scene.

    Attributes:
        static: The static scene it was built from.
        num_fixtures: Fixtures (signals, then stop signs); a fixture's polygons share its depth.
        centre: (fixtures, 3) centre of each fixture's bounding sphere [m].
        radius: (fixtures,) its radius [m].
        depth_point: (fixtures, 3) the point whose depth orders the fixtures [m].
        poly_verts: (P, 8, 3) polygon vertices (shorter polygons repeat their last vertex) [m].
        poly_normal: (P, 3) outward unit normals.
        poly_color: RGB of each polygon.
        poly_owner: (P,) fixture of each polygon.
        poly_rank: (P,) drawing order within its fixture.
        lamp_centre: (L, 3) lamp centres [m].
        lamp_normal: (L, 2) the direction each lamp faces.
        lamp_owner: (L,) fixture of each lamp.
        lamp_state: Signal state (RED, YELLOW, GREEN) each lamp shows when lit.
        lamp_signal: Index in ``static.signals`` of each lamp's signal.
    """

    def __init__(self, static: StaticScene) -> None:
        self.static = static
        self._centre, self._radius, self._depth_point = [], [], []
        self._verts, self._normals, self._colors, self._owners, self._ranks = [], [], [], [], []
        self._lamp_c, self._lamp_n, self._lamp_owner, self._lamp_state, self._lamp_signal = (
            [],
            [],
            [],
            [],
            [],
        )
        fid = 0
        for k, sig in enumerate(static.signals):
            self._add_signal(fid, k, sig)
            fid += 1
        for sign in static.stop_signs:
            self._add_stop_sign(fid, sign)
            fid += 1
        self.num_fixtures = fid
        self.centre = np.asarray(self._centre, np.float64).reshape(-1, 3)
        self.radius = np.asarray(self._radius, np.float64)
        self.depth_point = np.asarray(self._depth_point, np.float64).reshape(-1, 3)
        self.poly_verts = np.asarray(self._verts, np.float64).reshape(-1, 8, 3)
        self.poly_normal = np.asarray(self._normals, np.float64).reshape(-1, 3)
        self.poly_color = self._colors
        self.poly_owner = np.asarray(self._owners, np.intp)
        self.poly_rank = np.asarray(self._ranks, np.intp)
        self.lamp_centre = np.asarray(self._lamp_c, np.float64).reshape(-1, 3)
        self.lamp_normal = np.asarray(self._lamp_n, np.float64).reshape(-1, 2)
        self.lamp_owner = np.asarray(self._lamp_owner, np.intp)
        self.lamp_state = self._lamp_state
        self.lamp_signal = self._lamp_signal

    def _add_poly(self, owner: int, rank: int, poly: np.ndarray, normal, color) -> None:
        pad = np.concatenate([poly, np.repeat(poly[-1:], 8 - len(poly), axis=0)])
        self._verts.append(pad)
        self._normals.append(np.asarray(normal, np.float64))
        self._colors.append(color)
        self._owners.append(owner)
        self._ranks.append(rank)

    def _add_box(self, owner: int, rank: int, center, ax, ay, half, color) -> None:
        """The six faces of a box (half sizes ``half`` along ``ax``, ``ay`` and up), sun-shaded."""
        a, b, hz = half
        ex = np.array([ax[0], ax[1], 0.0]) * a
        ey = np.array([ay[0], ay[1], 0.0]) * b
        ez = np.array([0.0, 0.0, hz])
        for n_vec, u_vec, v_vec in (
            (ex, ey, ez),
            (-ex, ey, ez),
            (ey, ex, ez),
            (-ey, ex, ez),
            (ez, ex, ey),
            (-ez, ex, ey),
        ):
            fc = center + n_vec
            quad = np.array(
                [fc + u_vec + v_vec, fc - u_vec + v_vec, fc - u_vec - v_vec, fc + u_vec - v_vec]
            )
            unit = n_vec / np.linalg.norm(n_vec)
            azimuth = math.atan2(unit[1], unit[0])
            shade = (
                _BOX_SHADE
                + _BOX_SHADE_UP * max(0.0, unit[2])
                + _BOX_SHADE_SUN * math.cos(azimuth - SUN_AZIMUTH) * (1 - abs(unit[2]))
            )
            self._add_poly(
                owner, rank, quad, unit, tuple(min(255, int(ch * shade)) for ch in color)
            )

    def _add_signal(self, fid: int, k: int, sig: SignalFixture) -> None:
        """A signal head (housing and three lamps) and its mast arm back to the pole."""
        head = np.asarray(sig.head, np.float64)
        pole = np.asarray(sig.pole, np.float64)
        facing = np.asarray(sig.facing, np.float64)
        side = np.array([-facing[1], facing[0]])
        d = head[:2] - pole
        length = float(np.hypot(*d))
        self._centre.append(np.array([*(0.5 * (head[:2] + pole)), head[2]]))
        self._radius.append(0.5 * length + _SIGNAL_CULL_MARGIN)
        self._depth_point.append(head)
        if length > MIN_ARM_LENGTH:
            ax = d / length
            mid = np.array([*(pole + 0.5 * d), head[2] + 0.5 * HEAD_HEIGHT + _ARM_ABOVE_HEAD])
            half = (0.5 * length + _ARM_OVERHANG, 0.5 * ARM_THICKNESS, 0.5 * ARM_THICKNESS)
            self._add_box(fid, 0, mid, ax, np.array([-ax[1], ax[0]]), half, _ARM)
        half = (0.5 * HEAD_DEPTH, 0.5 * HEAD_WIDTH, 0.5 * HEAD_HEIGHT)
        self._add_box(fid, 1, head, facing, side, half, _HOUSING)
        front = head + np.array([facing[0], facing[1], 0.0]) * (0.5 * HEAD_DEPTH + _LAMP_PROUD)
        for state, dz in ((RED, LAMP_SPACING), (YELLOW, 0.0), (GREEN, -LAMP_SPACING)):
            self._lamp_c.append(front + np.array([0.0, 0.0, dz]))
            self._lamp_n.append(facing)
            self._lamp_owner.append(fid)
            self._lamp_state.append(state)
            self._lamp_signal.append(k)

    def _add_stop_sign(self, fid: int, sign: StopSignFixture) -> None:
        """A stop-sign plate: white rim, red octagon, a white bar for the lettering, grey back."""
        center = np.asarray(sign.center, np.float64)
        facing = np.array([sign.facing[0], sign.facing[1], 0.0])
        side = np.array([-facing[1], facing[0], 0.0])
        up = np.array([0.0, 0.0, 1.0])

        def octagon(r: float, offset: float) -> np.ndarray:
            return (
                center[None, :]
                + facing[None, :] * offset
                + side[None, :] * (r * np.cos(_OCTAGON_ANGLES))[:, None]
                + up[None, :] * (r * np.sin(_OCTAGON_ANGLES))[:, None]
            )

        self._centre.append(center)
        self._radius.append(STOP_PLATE_RADIUS + _STOP_CULL_MARGIN)
        self._depth_point.append(center)
        bx, bz = _BAR_HALF_LENGTH * STOP_PLATE_RADIUS, _BAR_HALF_HEIGHT * STOP_PLATE_RADIUS
        bar = np.array(
            [center + facing * _BAR_OFFSET + side * sx * bx + up * sz * bz for sx, sz in _BAR]
        )
        R = STOP_PLATE_RADIUS
        self._add_poly(fid, 0, octagon(R, 0.0), facing, _SIGN_WHITE)
        self._add_poly(fid, 1, octagon(_SIGN_RED_RATIO * R, _SIGN_RED_OFFSET), facing, _SIGN_RED)
        self._add_poly(fid, 2, bar, facing, _SIGN_WHITE)
        self._add_poly(fid, 0, octagon(R, _SIGN_BACK_OFFSET)[::-1], -facing, _SIGN_BACK)
