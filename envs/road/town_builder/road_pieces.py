"""Road pieces: the straights and quarter-circle curves a road's centre line is made of.

A road runs from one junction arm's stop line to another's; on the ring road it turns the ring's
corners with a curve of radius ``corner_radius`` tangent to both straights. Each piece gives the
road's dense centre line (rendering, sidewalks) and one highway-env lane per lane position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, LineType, StraightLane

from pcsg_bench.envs.road.frame import circular_lane
from pcsg_bench.envs.road.town_builder.plane import Vec, add, left_of, right_of

__all__ = [
    "ARC_SAMPLES",
    "LINE_SAMPLE_SPACING",
    "ArcPiece",
    "LinePiece",
    "RoadPiece",
    "centerline_pieces",
    "sample_centerline",
]

LINE_SAMPLE_SPACING = 2.0  # [m] largest spacing of a straight's centre-line samples
ARC_SAMPLES = 24  # centre-line samples of a corner curve


@dataclass(frozen=True)
class LinePiece:
    """A straight from ``start`` to ``end`` (centre line, world frame) [m]."""

    start: Vec
    end: Vec

    def reversed(self) -> LinePiece:
        """The same straight driven the other way."""
        return LinePiece(self.end, self.start)

    def points(self) -> np.ndarray:
        """Centre-line samples (n, 2), ends included, at most ``LINE_SAMPLE_SPACING`` apart."""
        L = math.dist(self.start, self.end)
        t = np.linspace(0.0, 1.0, max(2, int(L / LINE_SAMPLE_SPACING) + 1))
        return np.outer(1 - t, self.start) + np.outer(t, self.end)

    def lane(self, off_right: float, width: float, speed_limit: float) -> AbstractLane:
        """The lane ``off_right`` metres to the right of the centre line."""
        p, q = self.start, self.end
        d = np.subtract(q, p) / math.dist(p, q)
        r = (d[1], -d[0])
        return StraightLane(
            add(p, r, off_right),
            add(q, r, off_right),
            width=width,
            line_types=(LineType.NONE, LineType.NONE),
            speed_limit=speed_limit,
        )


@dataclass(frozen=True)
class ArcPiece:
    """A circular curve of the centre line.

    Attributes:
        center: Circle centre (x, y) [m].
        radius: Centre-line radius [m].
        phase: Polar angle of the start point around ``center`` [rad].
        sweep: Signed angle swept (> 0: counter-clockwise, a left curve) [rad].
    """

    center: Vec
    radius: float
    phase: float
    sweep: float

    def reversed(self) -> ArcPiece:
        """The same curve driven the other way."""
        return ArcPiece(self.center, self.radius, self.phase + self.sweep, -self.sweep)

    def points(self) -> np.ndarray:
        """``ARC_SAMPLES`` centre-line samples (n, 2), ends included."""
        c, R = self.center, self.radius
        a = self.phase + np.linspace(0.0, self.sweep, ARC_SAMPLES)
        return np.stack([c[0] + R * np.cos(a), c[1] + R * np.sin(a)], axis=1)

    def lane(self, off_right: float, width: float, speed_limit: float) -> AbstractLane:
        """The lane ``off_right`` metres to the right of the centre line."""
        # A left (counter-clockwise) curve has its right side outside, a right curve inside.
        radius = self.radius + off_right if self.sweep > 0 else self.radius - off_right
        return circular_lane(self.center, radius, self.phase, self.sweep, width, speed_limit)


RoadPiece = LinePiece | ArcPiece


def centerline_pieces(
    start: Vec, corners: list[tuple[Vec, Vec, Vec]], end: Vec, corner_radius: float
) -> list[RoadPiece]:
    """The pieces of a road from ``start`` to ``end`` turning the given grid corners.

    Args:
        start: First stop line's centre-line point [m].
        corners: ``(previous node, corner node, next node)`` positions of each corner turned.
        end: Last stop line's centre-line point [m].
        corner_radius: Radius of the corner curves [m].
    """
    pieces: list[RoadPiece] = []
    cursor = start
    R = corner_radius
    for prev, corner, nxt in corners:
        d_in = np.sign(np.subtract(corner, prev))
        d_out = np.sign(np.subtract(nxt, corner))
        d_in, d_out = (float(d_in[0]), float(d_in[1])), (float(d_out[0]), float(d_out[1]))
        t1 = add(corner, d_in, -R)
        t2 = add(corner, d_out, R)
        turn = d_in[0] * d_out[1] - d_in[1] * d_out[0]  # > 0: left
        normal = left_of(d_in) if turn > 0 else right_of(d_in)
        c = add(t1, normal, R)
        phase0 = math.atan2(t1[1] - c[1], t1[0] - c[0])
        pieces.append(LinePiece(cursor, t1))
        pieces.append(ArcPiece(c, R, phase0, math.copysign(math.pi / 2, turn)))
        cursor = t2
    pieces.append(LinePiece(cursor, end))
    return pieces


def sample_centerline(pieces: list[RoadPiece]) -> np.ndarray:
    """Dense centre line (n, 2) of consecutive pieces (shared end points kept once)."""
    pts = [p.points() for p in pieces]
    return np.concatenate([pts[0]] + [q[1:] for q in pts[1:]])
