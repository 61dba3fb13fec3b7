"""Coordinate frames: the one module that knows how our frames relate to highway-env's.

World frame: x east, y north, z up, yaw counter-clockwise from +x, SI units. Every module of
pcsg-bench works in this frame.

highway-env draws in a screen frame (y down), but its lane and vehicle *maths* is frame-agnostic:
``StraightLane``/``CircularLane`` positions, headings, local coordinates and the kinematic bicycle
integrate the same way in a y-up frame. We therefore build highway-env lanes directly in world
coordinates, and the only places where highway-env's conventions differ from ours are:

* **Lateral lane coordinate.** highway-env's ``lateral > 0`` is the lane's ``direction_lateral =
  (-dy, dx)``: to the driver's *left* in our y-up frame (it is "right" only on highway-env's
  y-down screen). :func:`left_normal` is that vector.
* **Arc orientation.** ``CircularLane(clockwise=True)`` increases the polar phase, which is
  counter-clockwise (a left turn) in a y-up frame. :func:`circular_lane` takes ``ccw`` instead.
* **Steering sign.** CARLA's ``VehicleControl.steer > 0`` turns right; in a y-up frame a right turn
  decreases yaw. :func:`wheel_angle_from_steer` converts the action to a signed wheel angle.
* **Drawing.** Images are drawn with row 0 at the top: :func:`world_to_pixel` is the one world →
  image transform used by every rasteriser.

Ego frame (observations, labels): x forward, y left, z up, origin at the ego's rear-axle centre on
the ground; see :func:`world_to_ego`.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import CircularLane, LineType

__all__ = [
    "circular_lane",
    "ego_to_world",
    "left_normal",
    "wheel_angle_from_steer",
    "world_to_ego",
    "world_to_pixel",
    "wrap_angle",
]


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def left_normal(heading: float) -> tuple[float, float]:
    """Unit vector to the left of ``heading`` (highway-env's positive lateral direction)."""
    return (-math.sin(heading), math.cos(heading))


def circular_lane(
    center: tuple[float, float],
    radius: float,
    start_phase: float,
    sweep: float,
    width: float,
    speed_limit: float,
) -> CircularLane:
    """Build a highway-env arc lane in the world frame.

    Args:
        center: Arc centre (world frame) [m].
        radius: Centre-line radius [m].
        start_phase: Polar angle of the start point around ``center`` [rad].
        sweep: Signed swept angle [rad]: positive = counter-clockwise (a left turn).
        width: Lane width [m].
        speed_limit: Lane speed limit [m/s].
    """
    ccw = sweep > 0
    # highway-env's ``clockwise=True`` means "phase increases", i.e. counter-clockwise in y-up.
    return CircularLane(
        center,
        radius,
        start_phase,
        start_phase + sweep,
        clockwise=ccw,
        width=width,
        line_types=(LineType.NONE, LineType.NONE),
        speed_limit=speed_limit,
    )


def wheel_angle_from_steer(steer: float, max_wheel_angle: float) -> float:
    """Signed front-wheel angle [rad] (positive = left, yaw increases) from a CARLA steer command."""
    return -steer * max_wheel_angle


def world_to_ego(points: np.ndarray, origin: tuple[float, float], yaw: float) -> np.ndarray:
    """Express world points (..., 2) in an ego frame at ``origin`` with heading ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(points, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    x = d[..., 0] * c + d[..., 1] * s
    y = -d[..., 0] * s + d[..., 1] * c
    return np.stack([x, y], axis=-1)


def ego_to_world(points: np.ndarray, origin: tuple[float, float], yaw: float) -> np.ndarray:
    """Inverse of :func:`world_to_ego`."""
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.asarray(points, dtype=np.float64)
    x = origin[0] + p[..., 0] * c - p[..., 1] * s
    y = origin[1] + p[..., 0] * s + p[..., 1] * c
    return np.stack([x, y], axis=-1)


def world_to_pixel(
    points: np.ndarray, origin: tuple[float, float], px_per_m: float, height_px: int
) -> np.ndarray:
    """Map world points (..., 2) to image pixel coordinates (col, row) of a north-up map image.

    ``origin`` is the world position of the image's bottom-left corner; rows grow southwards.
    """
    p = np.asarray(points, dtype=np.float64)
    col = (p[..., 0] - origin[0]) * px_per_m
    row = height_px - (p[..., 1] - origin[1]) * px_per_m
    return np.stack([col, row], axis=-1)
