"""Town layout: the jittered street grid closed by a ring road, and where its junctions sit.

:func:`draw_grid` draws the grid lines, the lane count and parking of every street line, and
removes some interior street segments (turning four-way junctions into T-junctions).
:func:`place_junctions` puts a junction on every grid node except the ring's four corners (curves)
and sizes it from its streets: the box, the crosswalk and stop-line radii and its arms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcsg_bench.envs.road.town_model import (
    ARM_DIRECTIONS,
    CORNER_MARGIN,
    CROSSWALK_WIDTH,
    STOP_LINE_GAP,
    Arm,
    Junction,
)
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = ["Grid", "Node", "draw_grid", "place_junctions"]

Node = tuple[int, int]  # grid node (column i, row j)


@dataclass(frozen=True)
class Grid:
    """The street grid of a town.

    Attributes:
        spec: The town spec it was drawn from.
        xs: x of each vertical grid line (columns,) [m].
        ys: y of each horizontal grid line (rows,) [m].
        n_v: Lanes per direction of each vertical street line.
        n_h: Lanes per direction of each horizontal street line.
        park_v: Whether each vertical street line has parking strips.
        park_h: Whether each horizontal street line has parking strips.
        edges: Street segments ``(node, node)`` between neighbouring nodes.
        corners: The ring road's four corner nodes (curves, no junction).
    """

    spec: TownSpec
    xs: np.ndarray
    ys: np.ndarray
    n_v: list[int]
    n_h: list[int]
    park_v: list[bool]
    park_h: list[bool]
    edges: frozenset[tuple[Node, Node]]
    corners: frozenset[Node]

    def node_pos(self, n: Node) -> tuple[float, float]:
        """World position (x, y) of a grid node [m]."""
        return (float(self.xs[n[0]]), float(self.ys[n[1]]))

    def neighbours(self, n: Node) -> dict[str, Node]:
        """The nodes a street segment joins to ``n``, by arm name."""
        out = {}
        i, j = n
        for name, (dx, dy) in ARM_DIRECTIONS.items():
            m = (i + int(dx), j + int(dy))
            if (n, m) in self.edges or (m, n) in self.edges:
                out[name] = m
        return out

    def street_lanes(self, n: Node, arm: str) -> tuple[int, float]:
        """(lanes per direction, curb offset) of the street leaving node ``n`` through ``arm``."""
        w = self.spec.lane_width
        if arm in ("E", "W"):
            lanes, park = self.n_h[n[1]], self.park_h[n[1]]
        else:
            lanes, park = self.n_v[n[0]], self.park_v[n[0]]
        return lanes, lanes * w + (self.spec.parking_width if park else 0.0)

    def junction_nodes(self) -> list[Node]:
        """The nodes that get a junction (all but the ring's corners), in junction-id order."""
        s = self.spec
        return sorted(
            (i, j) for i in range(s.columns) for j in range(s.rows) if (i, j) not in self.corners
        )


def draw_grid(spec: TownSpec, rng: np.random.Generator) -> Grid:
    """Draw the grid lines, lane counts, parking and street segments of a town.

    Args:
        spec: The town spec.
        rng: The town generator (its first draws).
    """
    s = spec
    xs = np.concatenate([[0.0], np.cumsum(rng.uniform(s.block_min, s.block_max, s.columns - 1))])
    ys = np.concatenate([[0.0], np.cumsum(rng.uniform(s.block_min, s.block_max, s.rows - 1))])
    interior_v = rng.random(s.columns) < s.two_lane_fraction
    interior_h = rng.random(s.rows) < s.two_lane_fraction
    n_v = [
        s.ring_lanes if i in (0, s.columns - 1) else (2 if interior_v[i] else 1)
        for i in range(s.columns)
    ]
    n_h = [
        s.ring_lanes if j in (0, s.rows - 1) else (2 if interior_h[j] else 1) for j in range(s.rows)
    ]
    park_v = rng.random(s.columns) < s.parking_fraction
    park_h = rng.random(s.rows) < s.parking_fraction
    corners = {(0, 0), (s.columns - 1, 0), (0, s.rows - 1), (s.columns - 1, s.rows - 1)}
    return Grid(
        spec=spec,
        xs=xs,
        ys=ys,
        n_v=n_v,
        n_h=n_h,
        # The ring road gets no parking: its corner curves are tight enough already.
        park_v=[bool(park_v[i]) and 0 < i < s.columns - 1 for i in range(s.columns)],
        park_h=[bool(park_h[j]) and 0 < j < s.rows - 1 for j in range(s.rows)],
        edges=frozenset(_street_segments(spec, rng)),
        corners=frozenset(corners),
    )


def _street_segments(spec: TownSpec, rng: np.random.Generator) -> set[tuple[Node, Node]]:
    """Every neighbour pair of the grid, less ``removed_fraction`` of the interior segments."""
    s = spec
    edges = set()
    for i in range(s.columns):
        for j in range(s.rows):
            if i + 1 < s.columns:
                edges.add(((i, j), (i + 1, j)))
            if j + 1 < s.rows:
                edges.add(((i, j), (i, j + 1)))
    degree = {(i, j): 0 for i in range(s.columns) for j in range(s.rows)}
    for a, b in edges:
        degree[a] += 1
        degree[b] += 1

    def interior(n: Node) -> bool:
        return 0 < n[0] < s.columns - 1 and 0 < n[1] < s.rows - 1

    candidates = sorted(e for e in edges if interior(e[0]) and interior(e[1]))
    rng.shuffle(candidates)
    n_remove = round(s.removed_fraction * len(candidates))
    removed = 0
    for a, b in candidates:
        if removed >= n_remove:
            break
        # Only four-way nodes lose an arm, so no node ends with two arms (a bend or a dead end).
        if degree[a] == 4 and degree[b] == 4:
            edges.discard((a, b))
            degree[a] -= 1
            degree[b] -= 1
            removed += 1
    return edges


def place_junctions(grid: Grid, controls: list[str]) -> tuple[list[Junction], dict[Node, int]]:
    """A junction (geometry and arms, no lanes yet) on every junction node.

    Args:
        grid: The street grid.
        controls: The control of each junction, in :meth:`Grid.junction_nodes` order.

    Returns:
        The junctions by id and the junction id of each node.
    """
    s = grid.spec
    junctions: list[Junction] = []
    node_junction: dict[Node, int] = {}
    for jid, (n, control) in enumerate(zip(grid.junction_nodes(), controls, strict=True)):
        nv, cv = grid.street_lanes(n, "N")
        nh, ch = grid.street_lanes(n, "E")
        r_cw = max(cv, ch) + CORNER_MARGIN
        arms = {}
        for name in grid.neighbours(n):
            n_l, curb = grid.street_lanes(n, name)
            arms[name] = Arm(junction=jid, name=name, road=-1, n_lanes=n_l, curb=curb)
        junction = Junction(
            id=jid,
            center=grid.node_pos(n),
            arms=arms,
            control=control,
            half_x=nv * s.lane_width,
            half_y=nh * s.lane_width,
            r_crosswalk=r_cw,
            r_stop=r_cw + CROSSWALK_WIDTH + STOP_LINE_GAP,
            yellow=s.yellow,
            all_red=s.all_red,
        )
        junctions.append(junction)
        node_junction[n] = jid
    return junctions, node_junction
