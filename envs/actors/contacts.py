"""Contacts between footprints: overlap depth and the direction that separates two solids.

Every solid of the world (the ego, background vehicles and cyclists, static obstacles, buildings,
poles, parked cars) has a rectangular footprint: a centre, a yaw and half-extents. Two convex
footprints overlap exactly when no separating axis exists among their edge normals (the
separating axis theorem); the smallest overlap over those axes is the *penetration depth* and
its axis the direction along which the shortest move separates them. The world uses it to keep
the ego out of every solid (:meth:`pcsg_bench.envs.world.World.step`), and the tests use it to
check that no step ends with the ego inside one.

Pure-Python arithmetic on four axes: for two rectangles this is several times faster than numpy
on arrays of four points, and it runs for every candidate pair of every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pcsg_bench.envs.actors.base import Actor

__all__ = ["Footprint", "Penetration", "footprint", "penetration"]


@dataclass(frozen=True)
class Footprint:
    """A rectangular footprint.

    Attributes:
        x: Centre x [m].
        y: Centre y [m].
        yaw: Heading of the long side [rad].
        half_length: Half the extent along the heading [m].
        half_width: Half the extent across the heading [m].
    """

    x: float
    y: float
    yaw: float
    half_length: float
    half_width: float


@dataclass(frozen=True)
class Penetration:
    """How deep two footprints overlap.

    Attributes:
        depth: Shortest translation that separates them [m] (0 when they do not overlap).
        nx: x of the unit direction to move the *first* footprint to separate them.
        ny: y of that direction.
    """

    depth: float
    nx: float = 0.0
    ny: float = 0.0


_APART = Penetration(0.0)


def footprint(actor: Actor) -> Footprint:
    """The footprint of any world object with ``position``, ``heading``, ``LENGTH``, ``WIDTH``."""
    return Footprint(
        float(actor.position[0]),
        float(actor.position[1]),
        float(actor.heading),
        0.5 * float(actor.LENGTH),
        0.5 * float(actor.WIDTH),
    )


def penetration(a: Footprint, b: Footprint) -> Penetration:
    """Penetration depth of ``a`` into ``b`` and the direction that moves ``a`` out of ``b``.

    Touching (zero overlap) counts as apart.
    """
    ca, sa = math.cos(a.yaw), math.sin(a.yaw)
    cb, sb = math.cos(b.yaw), math.sin(b.yaw)
    dx, dy = b.x - a.x, b.y - a.y
    best = math.inf
    bx = by = 0.0
    for nx, ny in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = a.half_length * abs(ca * nx + sa * ny) + a.half_width * abs(-sa * nx + ca * ny)
        rb = b.half_length * abs(cb * nx + sb * ny) + b.half_width * abs(-sb * nx + cb * ny)
        d = dx * nx + dy * ny
        overlap = ra + rb - abs(d)
        if overlap <= 0.0:
            return _APART
        if overlap < best:
            best = overlap
            # ``a`` moves away from ``b``: against the centre-to-centre direction on this axis.
            sign = -1.0 if d > 0.0 else 1.0
            bx, by = sign * nx, sign * ny
    return Penetration(best, bx, by)
