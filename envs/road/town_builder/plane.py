"""2-D vector and polyline helpers of the town builder (points are ``(x, y)`` in the world frame).

Vectors are plain ``(x, y)`` pairs; polylines are (n, 2) arrays.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "add",
    "band_polygon",
    "heading",
    "left_of",
    "offset_polyline",
    "points_in_quad",
    "right_of",
]

Vec = tuple[float, float]


def right_of(d: Vec) -> Vec:
    """``d`` turned 90° clockwise (its right-hand side in the y-up world frame)."""
    return (d[1], -d[0])


def left_of(d: Vec) -> Vec:
    """``d`` turned 90° counter-clockwise."""
    return (-d[1], d[0])


def add(p, q, k: float = 1.0) -> Vec:
    """``p + k·q``."""
    return (p[0] + k * q[0], p[1] + k * q[1])


def heading(d: Vec) -> float:
    """Heading of a direction [rad]."""
    return math.atan2(d[1], d[0])


def offset_polyline(points: np.ndarray, offset: float) -> np.ndarray:
    """Offset a polyline to its left by ``offset`` (negative = right), using vertex normals."""
    d = np.gradient(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return points + offset * normal


def band_polygon(points: np.ndarray, left: float, right: float) -> np.ndarray:
    """Polygon covering lateral offsets [-right, +left] around a polyline."""
    return np.concatenate([offset_polyline(points, left), offset_polyline(points, -right)[::-1]])


def points_in_quad(points: np.ndarray, quad: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether points (n, 2) lie inside a convex quadrilateral grown by ``margin``."""
    center = quad.mean(axis=0)
    inside = np.ones(len(points), dtype=bool)
    for k in range(4):
        p, q = quad[k], quad[(k + 1) % 4]
        edge = q - p
        normal = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
        if np.dot(center - p, normal) > 0:
            normal = -normal  # outward
        inside &= (points - p) @ normal <= margin
    return inside
