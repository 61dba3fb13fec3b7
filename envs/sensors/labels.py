"""Privileged labels of a frame (``docs/contracts.md`` §Labels): segmentations, light, stop sign, stop line.

* ``seg_topdown`` (:func:`topdown_segmentation`): the 4-class grid cell-aligned with
  ``lidar_bev`` (same ego-frame window: 32 m ahead × ±16 m, row 0 farthest ahead, column 0
  farthest left). Ground cells come from the town's ground map (0 lanes and junction areas,
  1 sidewalks / parking strips / verges, 3 lane markings, centre lines, stop lines, crosswalk
  stripes); on top, footprints of buildings and poles (3), of vehicles, cyclists, pedestrians,
  obstacles and parked cars (2), and the signal heads, mast arms and stop-sign plates seen from
  above (3). The ego itself is not drawn.
* ``seg_front`` comes from the camera pass (:meth:`CameraFrame.segmentation`).
* ``traffic_light`` (:func:`traffic_light_label`): state of the light governing the ego's lane
  ahead: the junction arm whose stop line the ego's lane reaches next within 30 m
  (:meth:`World.upcoming_stop`); 0 red, 1 yellow, 2 green, 3 none (no such arm, or the arm is not
  signalised).
* ``stop_sign``: ``RouteCriteria.stop_pending`` (1 while the ego is inside a stop zone it has not
  yet served).
* ``stop_line`` (:func:`stop_line_label`): the endpoints of that arm's stop line in the ego frame
  when it is controlled by a light or a stop sign, NaN otherwise.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np

from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.envs.sensors.scene import (
    ARM_THICKNESS,
    HEAD_DEPTH,
    HEAD_WIDTH,
    MIN_ARM_LENGTH,
    SEG_OTHER,
    STOP_PLATE_RADIUS,
    SceneFrame,
    Solids,
    StaticScene,
    Surface,
)

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = [
    "LABEL_DISTANCE",
    "NO_LIGHT",
    "stop_line_label",
    "topdown_segmentation",
    "traffic_light_label",
]

LABEL_DISTANCE = 30.0  # [m] lights and stop lines farther ahead are not labelled
NO_LIGHT = 3

_SHIFT = 3
_SCALE = 1 << _SHIFT
# Fixtures are looked up within FIXTURE_REACH_FACTOR · window size + FIXTURE_REACH_MARGIN of the
# ego (a generous bound on the window's farthest corner plus a mast arm) [m].
FIXTURE_REACH_FACTOR = 1.5
FIXTURE_REACH_MARGIN = 15.0
STOP_PLATE_HALF_DEPTH = 0.05  # [m] a stop-sign plate seen from above


def traffic_light_label(world: World, max_distance: float = LABEL_DISTANCE) -> int:
    """0 red, 1 yellow, 2 green of the light governing the ego's lane ahead; 3 none."""
    stop = world.upcoming_stop(max_distance)
    if stop is None:
        return NO_LIGHT
    junction, arm_name, _ = stop
    arm = world.town.junctions[junction].arms[arm_name]
    if arm.signal_head is None:
        return NO_LIGHT
    return int(world.signals.state(junction, arm_name, world.time))


def stop_line_label(world: World, max_distance: float = LABEL_DISTANCE) -> np.ndarray:
    """(2, 2) float32 ego-frame endpoints of the next light/stop-sign stop line; NaN if none."""
    out = np.full((2, 2), np.nan, np.float32)
    stop = world.upcoming_stop(max_distance)
    if stop is None:
        return out
    junction, arm_name, _ = stop
    arm = world.town.junctions[junction].arms[arm_name]
    if arm.signal_head is None and not arm.stop_controlled:
        return out
    ego = world.ego
    return world_to_ego(arm.stop_line, ego.rear_axle, ego.heading).astype(np.float32)


def topdown_segmentation(
    frame: SceneFrame, static: StaticScene, local: Solids, bev_size: int, px_per_m: float
) -> np.ndarray:
    """``seg_topdown`` (bev_size, bev_size) uint8, cell-aligned with ``lidar_bev``.

    Args:
        frame: The step's scene (ego pose).
        static: The town's static scene (ground map, fixtures).
        local: Every solid in the ego frame.
        bev_size: Grid side [cells].
        px_per_m: Grid resolution [cells/m].
    """
    ground = static.ground
    ext = bev_size / px_per_m
    inv = 1.0 / px_per_m
    # BEV index coordinates (col, row) -> ego frame -> world -> ground-map index coordinates.
    E = np.array([[0.0, -inv, ext - 0.5 * inv], [-inv, 0.0, 0.5 * ext - 0.5 * inv], [0, 0, 1.0]])
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    ox, oy = frame.origin
    T = np.array([[c, -s, ox], [s, c, oy], [0.0, 0.0, 1.0]])
    M = ground.world_to_index_matrix() @ T @ E
    codes = cv2.warpAffine(
        ground.index,
        M[:2],
        (bev_size, bev_size),
        flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=int(Surface.GRASS),
    )
    seg = ground.topdown_class[codes]

    def to_px(xy: np.ndarray) -> np.ndarray:
        col = (0.5 * ext - xy[..., 1]) * px_per_m - 0.5
        row = (ext - xy[..., 0]) * px_per_m - 0.5
        return np.round(np.stack([col, row], axis=-1) * _SCALE).astype(np.int32)

    R = local.radius
    keep = (local.x + R > 0.0) & (local.x - R < ext) & (np.abs(local.y) - R < 0.5 * ext)
    inside = local.take(np.flatnonzero(keep))
    if len(inside):
        corners = to_px(inside.corners())
        # Layout (buildings, poles) first, objects on top of it.
        order = np.argsort(inside.seg == SEG_OTHER, kind="stable")[::-1]
        for k in order:
            cv2.fillConvexPoly(seg, corners[k], int(inside.seg[k]), cv2.LINE_8, _SHIFT)
    # Overhead signal infrastructure, seen from above.
    for poly in _fixture_footprints(frame, static, ext):
        cv2.fillConvexPoly(seg, to_px(poly), SEG_OTHER, cv2.LINE_8, _SHIFT)
    return seg


def _rect(center: np.ndarray, axis: np.ndarray, half_l: float, half_w: float) -> np.ndarray:
    side = np.array([-axis[1], axis[0]])
    return np.array(
        [
            center + axis * half_l + side * half_w,
            center - axis * half_l + side * half_w,
            center - axis * half_l - side * half_w,
            center + axis * half_l - side * half_w,
        ]
    )


def _fixture_footprints(frame: SceneFrame, static: StaticScene, ext: float) -> list[np.ndarray]:
    """Ego-frame footprints of signal heads, mast arms and stop-sign plates near the window."""
    out = []
    ox, oy = frame.origin
    reach = (ext * FIXTURE_REACH_FACTOR + FIXTURE_REACH_MARGIN) ** 2
    yaw = frame.yaw
    c, s = math.cos(yaw), math.sin(yaw)

    def rot(v) -> np.ndarray:
        return np.array([v[0] * c + v[1] * s, -v[0] * s + v[1] * c])

    for k in np.flatnonzero(
        (static.signal_xy[:, 0] - ox) ** 2 + (static.signal_xy[:, 1] - oy) ** 2 < reach
    ):
        sig = static.signals[k]
        head = world_to_ego(np.array(sig.head[:2]), frame.origin, yaw)
        pole = world_to_ego(np.array(sig.pole), frame.origin, yaw)
        facing = rot(sig.facing)
        out.append(_rect(head, facing, 0.5 * HEAD_DEPTH, 0.5 * HEAD_WIDTH))
        d = head - pole
        length = float(np.hypot(*d))
        if length > MIN_ARM_LENGTH:
            out.append(_rect(pole + 0.5 * d, d / length, 0.5 * length, 0.5 * ARM_THICKNESS))
    for k in np.flatnonzero(
        (static.stop_xy[:, 0] - ox) ** 2 + (static.stop_xy[:, 1] - oy) ** 2 < reach
    ):
        sign = static.stop_signs[k]
        center = world_to_ego(np.array(sign.center[:2]), frame.origin, yaw)
        out.append(_rect(center, rot(sign.facing), STOP_PLATE_HALF_DEPTH, STOP_PLATE_RADIUS))
    return out
