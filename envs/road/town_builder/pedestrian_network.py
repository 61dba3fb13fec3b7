"""The pedestrian network: sidewalk centre lines and crosswalks as a graph pedestrians walk on.

Nodes are the two sidewalk ends of every crosswalk (``R``: the right end looking out of the
junction along the arm, ``L``: the left end). Edges are the crosswalks, the sidewalk around each
junction corner (an arc following the curb fillet) or straight past a T-junction's missing arm,
and both sidewalks of every road from one junction's crosswalk to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pcsg_bench.envs.road.lanes import LaneTable
from pcsg_bench.envs.road.town_builder.plane import add, offset_polyline
from pcsg_bench.envs.road.town_model import (
    ARM_DIRECTIONS,
    CCW_NEXT,
    CROSSWALK_WIDTH,
    OPPOSITE,
    Crosswalk,
    Junction,
    LaneInfo,
    PedEdge,
    Road,
)
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = [
    "CORNER_ARC_SAMPLES",
    "FILLET_MAX_RADIUS",
    "FILLET_MIN_RADIUS",
    "FILLET_STEP",
    "PedestrianNetwork",
    "build_pedestrian_network",
]

FILLET_MAX_RADIUS = 8.0  # [m] largest curb fillet at a junction corner
FILLET_MIN_RADIUS = 1.0  # [m] smallest curb fillet (when the right turn hugs the corner)
FILLET_STEP = 0.25  # [m] fillet radii tried from the largest down
FILLET_TOLERANCE = 0.05  # [m] a right-turn lane may reach this far over the fillet's curb
FILLET_SIDEWALK_MARGIN = 0.5  # [m] fillet radius kept beyond half the sidewalk width
CORNER_ARC_SAMPLES = 10  # points of the sidewalk arc around a junction corner

NodeKey = tuple[int, str, str]  # (junction, arm, "R" | "L")


@dataclass(frozen=True)
class PedestrianNetwork:
    """The pedestrian graph of a town.

    Attributes:
        nodes: Node positions (n, 2) [m].
        edges: Edges by id.
        adjacency: Per node, the incident edge ids.
    """

    nodes: np.ndarray
    edges: list[PedEdge]
    adjacency: list[list[int]]


def build_pedestrian_network(
    spec: TownSpec,
    junctions: list[Junction],
    roads: list[Road],
    crosswalks: list[Crosswalk],
    info: list[LaneInfo],
    table: LaneTable,
) -> PedestrianNetwork:
    """The pedestrian network of a town whose lanes and furniture are laid.

    Args:
        spec: The town spec (sidewalk width, lane width).
        junctions: Junctions with their crosswalks and connectors.
        roads: Roads with their centre lines.
        crosswalks: Crosswalks by id.
        info: Lane roles (to find the right turn hugging each corner).
        table: Sampled lane geometry (the right turns' centre lines).
    """
    nodes: list[tuple[float, float]] = []
    node_id: dict[NodeKey, int] = {}
    edges: list[PedEdge] = []
    corners = _CornerPaths(spec, crosswalks, info, table)
    for j in junctions:
        for name, arm in j.arms.items():
            cw = crosswalks[arm.crosswalk]
            for side, p in zip(("R", "L"), cw.ends, strict=True):
                node_id[(j.id, name, side)] = len(nodes)
                nodes.append((float(p[0]), float(p[1])))
            a, b = node_id[(j.id, name, "R")], node_id[(j.id, name, "L")]
            edges.append(
                PedEdge(len(edges), a, b, np.array([nodes[a], nodes[b]]), "crosswalk", cw.id)
            )
        _add_corner_edges(j, corners, nodes, node_id, edges)
    for road in roads:
        _add_sidewalk_edges(spec, junctions, road, nodes, node_id, edges)
    adjacency: list[list[int]] = [[] for _ in nodes]
    for e in edges:
        adjacency[e.a].append(e.id)
        adjacency[e.b].append(e.id)
    return PedestrianNetwork(np.asarray(nodes, dtype=np.float64), edges, adjacency)


def _add_corner_edges(
    j: Junction,
    corners: _CornerPaths,
    nodes: list[tuple[float, float]],
    node_id: dict[NodeKey, int],
    edges: list[PedEdge],
) -> None:
    """Sidewalk edges around each corner of a junction, or straight past a missing arm."""
    for name in ARM_DIRECTIONS:
        if name not in j.arms:
            continue
        nxt = CCW_NEXT[name]
        if nxt in j.arms:
            pts = corners.path(j, name, nxt)
            a, b = node_id[(j.id, name, "L")], node_id[(j.id, nxt, "R")]
        else:
            opp = OPPOSITE[name]
            if opp not in j.arms or CCW_NEXT[nxt] != opp:
                continue
            a, b = node_id[(j.id, name, "L")], node_id[(j.id, opp, "R")]
            pts = np.array([nodes[a], nodes[b]])
        edges.append(PedEdge(len(edges), a, b, pts, "sidewalk"))


def _add_sidewalk_edges(
    spec: TownSpec,
    junctions: list[Junction],
    road: Road,
    nodes: list[tuple[float, float]],
    node_id: dict[NodeKey, int],
    edges: list[PedEdge],
) -> None:
    """The two sidewalks of a road, from crosswalk centre to crosswalk centre."""
    (ja, aa), (jb, ab) = road.ends
    JA, JB = junctions[ja], junctions[jb]
    ext0 = add(JA.center, ARM_DIRECTIONS[aa], JA.r_crosswalk + CROSSWALK_WIDTH / 2)
    ext1 = add(JB.center, ARM_DIRECTIONS[ab], JB.r_crosswalk + CROSSWALK_WIDTH / 2)
    line = np.concatenate([[ext0], road.centerline, [ext1]])
    side = road.curb + spec.sidewalk_width / 2
    for sign, sa, sb in ((1.0, "L", "R"), (-1.0, "R", "L")):
        pts = offset_polyline(line, sign * side)
        a, b = node_id[(ja, aa, sa)], node_id[(jb, ab, sb)]
        pts[0], pts[-1] = nodes[a], nodes[b]
        edges.append(PedEdge(len(edges), a, b, pts, "sidewalk"))


@dataclass(frozen=True)
class _CornerPaths:
    """Sidewalk arcs around junction corners, following curb fillets clear of the right turns."""

    spec: TownSpec
    crosswalks: list[Crosswalk]
    info: list[LaneInfo]
    table: LaneTable

    def path(self, j: Junction, d1: str, d2: str) -> np.ndarray:
        """Sidewalk centre line around the corner between arms d1 and d2 (d2 = d1 rotated +90°)."""
        s = self.spec
        a1, a2 = j.arms[d1], j.arms[d2]
        u1, u2 = ARM_DIRECTIONS[d1], ARM_DIRECTIONS[d2]
        rho = max(self.fillet_radius(j, d1, d2), s.sidewalk_width / 2 + FILLET_SIDEWALK_MARGIN)
        # Fillet centre: tangent to arm d1's curb line and arm d2's curb line. The sidewalk lies
        # inside the fillet circle (the block side), the carriageway outside it.
        f = add(add(j.center, u1, a2.curb + rho), u2, a1.curb + rho)
        r = rho - s.sidewalk_width / 2
        start = self.crosswalks[a1.crosswalk].ends[1]
        end = self.crosswalks[a2.crosswalk].ends[0]
        base = math.atan2(-u2[1], -u2[0])  # tangent point on arm d1's curb
        # ... sweeping to the tangent point on arm d2's curb.
        ang = base - np.linspace(0.0, math.pi / 2, CORNER_ARC_SAMPLES)
        arc = np.stack([f[0] + r * np.cos(ang), f[1] + r * np.sin(ang)], axis=1)
        return np.concatenate([[start], arc, [end]])

    def fillet_radius(self, j: Junction, d1: str, d2: str) -> float:
        """Largest curb fillet that keeps the hugging right-turn lane on the carriageway."""
        a1, a2 = j.arms[d1], j.arms[d2]
        u1, u2 = ARM_DIRECTIONS[d1], ARM_DIRECTIONS[d2]
        # The right turn from arm d1 into arm d2 hugs this corner.
        turn = [
            c for c in j.connectors if self.info[c].from_arm == d1 and self.info[c].to_arm == d2
        ]
        pts = np.concatenate([self.table.polyline(c) for c in turn]) if turn else None
        best = FILLET_MIN_RADIUS
        for rho in np.arange(FILLET_MAX_RADIUS, FILLET_MIN_RADIUS - 0.01, -FILLET_STEP):
            f = add(add(j.center, u1, a2.curb + rho), u2, a1.curb + rho)
            if (
                pts is None
                or np.min(np.linalg.norm(pts - np.asarray(f), axis=1))
                >= rho + self.spec.lane_width / 2 - FILLET_TOLERANCE
            ):
                best = float(rho)
                break
        return best
