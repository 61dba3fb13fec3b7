"""The lane network: every road's lanes and every junction's connector lanes, with their topology.

Lanes are highway-env lanes (``StraightLane``, ``CircularLane``) plus
:class:`~pcsg_bench.envs.road.lanes.TurnLane` for turns, registered in a highway-env
``RoadNetwork``; :class:`~pcsg_bench.envs.road.town_model.LaneInfo` records each lane's role and
its explicit successors (the traffic logic follows those, not highway-env's lane ids).

Node names: ``j{J}{arm}i`` is the stop line of arm ``arm`` of junction ``J`` (end of incoming
lanes), ``j{J}{arm}o`` the start of its outgoing lanes, ``r{R}{d}p{k}`` an intermediate node of
road ``R`` in direction ``d``. Lane ids on a road count from the centre line (0 = inner lane) to
the curb. Straight connectors keep every lane of their road (lane k to lane k); a turn is one
connector lane, from the curb lane (right turns) or the inner lane (left turns) into the same
side of the exit, so no turn crosses a straight movement of its own approach.
"""

from __future__ import annotations

import itertools

from highway_env.road.lane import AbstractLane, LineType, StraightLane
from highway_env.road.road import RoadNetwork

from pcsg_bench.envs.road.lanes import TurnLane
from pcsg_bench.envs.road.town_builder.layout import Grid, Node
from pcsg_bench.envs.road.town_builder.plane import add, heading, right_of
from pcsg_bench.envs.road.town_builder.road_pieces import (
    RoadPiece,
    centerline_pieces,
    sample_centerline,
)
from pcsg_bench.envs.road.town_model import ARM_DIRECTIONS, OPPOSITE, Arm, Junction, LaneInfo, Road
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = ["LaneNetwork"]

# Lane movement pairs (approach lane position, exit lane position) of one connector.
LanePairs = list[tuple[int, int]]


class LaneNetwork:
    """Lays a town's lanes into one highway-env network (kept private to the town builder).

    Args:
        spec: The town spec (lane width, speed limit).

    Attributes:
        network: The highway-env road network.
        lanes: Lanes by uid.
        info: Role and topology per lane uid.
    """

    def __init__(self, spec: TownSpec) -> None:
        self.spec = spec
        self.network = RoadNetwork()
        self.lanes: list[AbstractLane] = []
        self.info: list[LaneInfo] = []

    def add_lane(self, frm: str, to: str, lane: AbstractLane, info: LaneInfo) -> int:
        """Register a lane between two nodes; sets and returns its uid."""
        uid = len(self.lanes)
        lane_id = len(self.network.graph.get(frm, {}).get(to, []))
        self.network.add_lane(frm, to, lane)
        info.uid = uid
        info.index = (frm, to, lane_id)
        self.lanes.append(lane)
        self.info.append(info)
        return uid

    def link(self, a: int, b: int) -> None:
        """Make lane ``b`` a successor of lane ``a``."""
        self.info[a].successors.append(b)
        self.info[b].predecessors.append(a)

    # -------------------------------------------------------------------------- roads
    def lay_roads(
        self, grid: Grid, junctions: list[Junction], node_junction: dict[Node, int]
    ) -> list[Road]:
        """Walk from every junction arm to the next junction and lay that road's lanes."""
        roads: list[Road] = []
        seen = set()
        for j in junctions:
            n0 = next(n for n, k in node_junction.items() if k == j.id)
            for arm in j.arms:
                if (j.id, arm) in seen:
                    continue
                path, end_j, end_arm = _walk_to_junction(grid, node_junction, n0, arm)
                seen.add((j.id, arm))
                seen.add((end_j, end_arm))
                J0, J1 = junctions[j.id], junctions[end_j]
                start = add(J0.center, ARM_DIRECTIONS[arm], J0.r_stop)
                end = add(J1.center, ARM_DIRECTIONS[end_arm], J1.r_stop)
                corners = [
                    (grid.node_pos(path[k - 1]), grid.node_pos(path[k]), grid.node_pos(path[k + 1]))
                    for k in range(1, len(path) - 1)
                ]
                pieces = centerline_pieces(start, corners, end, self.spec.corner_radius)
                roads.append(self._lay_road(len(roads), J0, arm, J1, end_arm, pieces))
        return roads

    def _lay_road(
        self, rid: int, J0: Junction, arm_a: str, J1: Junction, arm_b: str, pieces: list[RoadPiece]
    ) -> Road:
        """The road from ``J0``'s arm ``arm_a`` to ``J1``'s ``arm_b`` and its lanes both ways."""
        n_lanes, curb = J0.arms[arm_a].n_lanes, J0.arms[arm_a].curb
        road = Road(
            id=rid,
            ends=((J0.id, arm_a), (J1.id, arm_b)),
            n_lanes=n_lanes,
            curb=curb,
            parking=curb > n_lanes * self.spec.lane_width + 1e-9,
            centerline=sample_centerline(pieces),
            lanes=[[], []],
        )
        J0.arms[arm_a].road = rid
        J1.arms[arm_b].road = rid
        ends = (J0.arms[arm_a], J1.arms[arm_b])
        for direction in (0, 1):
            seq = pieces if direction == 0 else [p.reversed() for p in reversed(pieces)]
            src, dst = ends if direction == 0 else ends[::-1]
            per_lane = self._lay_direction(road, direction, seq, src, dst)
            road.lanes[direction] = per_lane
            dst.in_lanes = [chain[-1] for chain in per_lane]
            src.out_lanes = [chain[0] for chain in per_lane]
        return road

    def _lay_direction(
        self, road: Road, direction: int, seq: list[RoadPiece], src: Arm, dst: Arm
    ) -> list[list[int]]:
        """The lanes of one direction of a road, per lane position and piece, linked."""
        w, n_lanes = self.spec.lane_width, road.n_lanes
        nodes = (
            [f"j{src.junction}{src.name}o"]
            + [f"r{road.id}d{direction}p{k}" for k in range(1, len(seq))]
            + [f"j{dst.junction}{dst.name}i"]
        )
        per_lane: list[list[int]] = [[] for _ in range(n_lanes)]
        for k, piece in enumerate(seq):
            for pos in range(n_lanes):
                off = (pos + 0.5) * w  # to the right of travel
                lane = piece.lane(off, w, self.spec.speed_limit)
                info = LaneInfo(
                    uid=-1,
                    index=("", "", 0),
                    kind="road",
                    road=road.id,
                    direction=direction,
                    piece=k,
                    lane_pos=pos,
                    n_lanes=n_lanes,
                )
                if k == 0:
                    info.starts_at = (src.junction, src.name)
                if k == len(seq) - 1:
                    info.ends_at = (dst.junction, dst.name)
                per_lane[pos].append(self.add_lane(nodes[k], nodes[k + 1], lane, info))
        for chain in per_lane:
            for a, b in itertools.pairwise(chain):
                self.link(a, b)
        for k in range(len(seq)):
            for pos in range(n_lanes):
                uid = per_lane[pos][k]
                if pos > 0:
                    self.info[uid].left = per_lane[pos - 1][k]
                if pos + 1 < n_lanes:
                    self.info[uid].right = per_lane[pos + 1][k]
        return per_lane

    # --------------------------------------------------------------------- connectors
    def lay_connectors(self, junctions: list[Junction]) -> None:
        """Every junction's connector lanes, from each arm to each other arm."""
        for j in junctions:
            for a, arm_a in j.arms.items():
                for b, arm_b in j.arms.items():
                    if b == a:
                        continue
                    movement = _movement(a, b)
                    for ka, kb in _lane_pairs(movement, arm_a, arm_b):
                        lane = self._connector_lane(j, a, b, ka, kb, movement)
                        info = LaneInfo(
                            uid=-1,
                            index=("", "", 0),
                            kind="connector",
                            junction=j.id,
                            lane_pos=ka,
                            n_lanes=arm_a.n_lanes,
                            movement=movement,
                            from_arm=a,
                            to_arm=b,
                        )
                        uid = self.add_lane(f"j{j.id}{a}i", f"j{j.id}{b}o", lane, info)
                        j.connectors.append(uid)
                        self.link(arm_a.in_lanes[ka], uid)
                        self.link(uid, arm_b.out_lanes[kb])

    def _connector_lane(
        self, j: Junction, a: str, b: str, ka: int, kb: int, movement: str
    ) -> AbstractLane:
        """The lane from lane position ``ka`` of arm ``a``'s stop line to ``kb`` of exit ``b``."""
        w, speed = self.spec.lane_width, self.spec.speed_limit
        ua, ub = ARM_DIRECTIONS[a], ARM_DIRECTIONS[b]
        A = add(add(j.center, ua, j.r_stop), right_of((-ua[0], -ua[1])), (ka + 0.5) * w)
        B = add(add(j.center, ub, j.r_stop), right_of(ub), (kb + 0.5) * w)
        if movement == "straight":
            return StraightLane(
                A, B, width=w, line_types=(LineType.NONE, LineType.NONE), speed_limit=speed
            )
        h_in = heading((-ua[0], -ua[1]))
        return TurnLane(A, h_in, B, heading(ub), width=w, speed_limit=speed)


def _walk_to_junction(
    grid: Grid, node_junction: dict[Node, int], n0: Node, arm: str
) -> tuple[list[Node], int, str]:
    """The grid path from junction node ``n0`` out through ``arm`` to the next junction.

    Returns:
        The path's nodes (both junction nodes included), the end junction and its arm.
    """
    path = [n0]
    prev, cur = n0, grid.neighbours(n0)[arm]
    while cur not in node_junction:
        path.append(cur)
        nxt = {k: v for k, v in grid.neighbours(cur).items() if v != prev}
        prev, cur = cur, next(iter(nxt.values()))
    path.append(cur)
    end_arm = next(k for k, v in grid.neighbours(cur).items() if v == prev)
    return path, node_junction[cur], end_arm


def _movement(a: str, b: str) -> str:
    """``"straight"``, ``"left"`` or ``"right"`` from approach arm ``a`` to exit arm ``b``."""
    if b == OPPOSITE[a]:
        return "straight"
    ua, ub = ARM_DIRECTIONS[a], ARM_DIRECTIONS[b]
    cross = -ua[0] * ub[1] + ua[1] * ub[0]
    return "left" if cross > 0 else "right"


def _lane_pairs(movement: str, arm_a: Arm, arm_b: Arm) -> LanePairs:
    """The (approach, exit) lane positions a movement connects.

    A straight keeps every lane; a turn is one lane, from the curb lane (right) or the inner lane
    (left) into the same side of the exit.
    """
    if movement == "straight":
        return [(k, k) for k in range(min(arm_a.n_lanes, arm_b.n_lanes))]
    if movement == "right":
        return [(arm_a.n_lanes - 1, arm_b.n_lanes - 1)]
    return [(0, 0)]
