"""Routes: lane sequences, the dense path (1 m), sparse goals and CARLA road options.

A route is what a CARLA leaderboard agent is given and scored against:

* the **dense path**: points every 1 m along the lanes to follow (lane changes interpolated
  over ``LANE_CHANGE_LENGTH``), each with its heading and road option; route completion and route
  deviation are measured on it;
* the **sparse goals**: the dense path downsampled to a point at every road-option change and at
  least every 50 m (as LB1.0 gives agents), each with its road option (the ``command``).

Routes are described by a :class:`RouteSpec`: a start on a road and the movement (``L``, ``R``,
``S``) at every junction passed, or a seed for a random route. :func:`build_route` turns a spec
into a :class:`Route` on its town.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from pcsg_bench.envs.road.town_model import Town

__all__ = [
    "LANE_CHANGE_LENGTH",
    "Route",
    "RouteOption",
    "RouteSpec",
    "build_route",
    "downsample_route",
    "random_route_spec",
]

LANE_CHANGE_LENGTH = 20.0  # [m] distance over which a route changes lane
SPARSE_DISTANCE = 50.0  # [m] maximum spacing of sparse goals (LB1.0)
# Lane changes before a turn [m]: on the longest piece of the approach, starting at least
# LANE_CHANGE_MIN_START into it and ending LANE_CHANGE_BEFORE_STOP before its end (or halfway);
# a piece needs LANE_CHANGE_LENGTH + LANE_CHANGE_MIN_SLACK of room.
LANE_CHANGE_MIN_START = 5.0
LANE_CHANGE_BEFORE_STOP = 25.0
LANE_CHANGE_MIN_SLACK = 10.0
LANE_CHANGE_END_MARGIN = 1.0  # the blend into the target lane ends this far before its end
ROUTE_END_BEFORE_ROAD_END = 15.0  # [m] a route ends at least this far before its last lane's end
MIN_FINAL_SPAN = 1.0  # [m] shortest stretch a route drives on its last lane
# Dense path [m].
FINE_STEP = 0.25  # lane sampling step before resampling
DENSE_SPACING = 1.0  # spacing of the dense route points
DENSE_END_TOLERANCE = 0.05  # the end is added as a point when farther than this from the last
# Random routes.
RANDOM_ROUTE_ATTEMPTS = 200  # starts drawn before giving up
RANDOM_ROUTE_MAX_JUNCTIONS = 60  # junction draws per start
RANDOM_START_MIN_ROAD = 40.0  # [m] shorter start roads are redrawn
RANDOM_START_MIN_S = 5.0  # [m] the start is drawn in [min_s, max(min_s_hi, road - margin)]
RANDOM_START_MIN_S_HI = 6.0
RANDOM_START_END_MARGIN = 30.0
RANDOM_END_S = 30.0  # [m] end_s of a random route that reaches min_length on its start road
RANDOM_MIN_END_S = 10.0  # [m] shortest end_s when trimming a route to max_length
RANDOM_LANE_CHANGE_ROAD = 80  # [m] a turn from another lane needs this much road before it
RANDOM_LENGTH_SLACK = (0.9, 1.1)  # accepted length: [min_length, max_length] times these


class RouteOption(IntEnum):
    """CARLA ``RoadOption`` values, shifted to start at 0 (as the ``command`` observation)."""

    LEFT = 0
    RIGHT = 1
    STRAIGHT = 2
    LANEFOLLOW = 3
    CHANGELANELEFT = 4
    CHANGELANERIGHT = 5


MOVEMENT_OPTION = {
    "left": RouteOption.LEFT,
    "right": RouteOption.RIGHT,
    "straight": RouteOption.STRAIGHT,
}
TURN_LETTER = {"L": "left", "R": "right", "S": "straight"}


@dataclass(frozen=True)
class RouteSpec:
    """How to build a route on a town.

    Either ``start`` + ``turns`` (explicit) or ``seed`` (random) must be given.

    Attributes:
        route_id: Unique id within its suite.
        town: Town name.
        start: ``(road, direction, lane_pos, s)``: starting lane position and distance along the
            road's centre line from its start [m].
        turns: Movement at each junction passed, in order: ``L``, ``R`` or ``S``.
        end_s: Distance driven into the last road after the last junction [m].
        seed: Random route: generator seed.
        min_length: Random route: shortest length [m].
        max_length: Random route: longest length [m].
        scenarios: Scenario definitions attached to the route (see the scenarios module).
    """

    route_id: str
    town: str
    start: tuple[int, int, int, float] | None = None
    turns: str = ""
    end_s: float = 30.0
    seed: int | None = None
    min_length: float = 200.0
    max_length: float = 600.0
    scenarios: tuple[dict, ...] = ()

    def __post_init__(self) -> None:
        if (self.start is None) == (self.seed is None):
            raise ValueError(
                f"RouteSpec {self.route_id!r}: give exactly one of start+turns or seed"
            )
        if any(c not in TURN_LETTER for c in self.turns):
            raise ValueError(f"RouteSpec {self.route_id!r}: turns may only contain L, R and S")
        if self.end_s <= 0:
            raise ValueError(f"RouteSpec {self.route_id!r}: end_s must be positive")
        if not 0 < self.min_length <= self.max_length:
            raise ValueError(f"RouteSpec {self.route_id!r}: need 0 < min_length <= max_length")

    def to_dict(self) -> dict:
        """JSON-serialisable form, every field (:meth:`from_dict` gives the spec back)."""
        return {
            "route_id": self.route_id,
            "town": self.town,
            "start": None if self.start is None else list(self.start),
            "turns": self.turns,
            "end_s": self.end_s,
            "seed": self.seed,
            "min_length": self.min_length,
            "max_length": self.max_length,
            "scenarios": [dict(sc) for sc in self.scenarios],
        }

    @classmethod
    def from_dict(cls, data: dict) -> RouteSpec:
        """The spec of a :meth:`to_dict` dict (e.g. read back from JSON).

        ``route_id`` and ``town`` are required, other keys take their defaults; ``start``
        becomes a tuple, each scenario a new dict.

        Raises:
            ValueError: Not a dict, a missing or unknown key, a value of the wrong type, or a
                spec that fails validation (one line).
        """
        if not isinstance(data, dict):
            raise ValueError(f"a route spec must be a JSON object, got {type(data).__name__}")
        rid = data.get("route_id")
        # Worded as __post_init__'s messages, which follow for the checks it does.
        name = f"RouteSpec {rid!r}" if isinstance(rid, str) else "RouteSpec"
        unknown = sorted(set(data) - _ROUTE_SPEC_KEYS)
        if unknown:
            raise ValueError(f"{name}: unknown keys {unknown}")
        for key in ("route_id", "town"):
            if not isinstance(data.get(key), str) or not data[key]:
                raise ValueError(f"{name}: {key!r} must be a non-empty string")
        start = data.get("start")
        if start is not None:
            if not (
                isinstance(start, (list, tuple))
                and len(start) == 4
                and all(_is_int(v) for v in start[:3])
                and _is_number(start[3])
            ):
                raise ValueError(
                    f"{name}: 'start' must be [road, direction, lane, s], got {start!r}"
                )
            start = (int(start[0]), int(start[1]), int(start[2]), start[3])
        seed = data.get("seed")
        if seed is not None and not _is_int(seed):
            raise ValueError(f"{name}: 'seed' must be an integer or null, got {seed!r}")
        if not isinstance(data.get("turns", ""), str):
            raise ValueError(f"{name}: 'turns' must be a string of L, R and S")
        for key in ("end_s", "min_length", "max_length"):
            if key in data and not _is_number(data[key]):
                raise ValueError(f"{name}: {key!r} must be a number, got {data[key]!r}")
        scenarios = data.get("scenarios", [])
        if not isinstance(scenarios, (list, tuple)) or not all(
            isinstance(sc, dict) for sc in scenarios
        ):
            raise ValueError(f"{name}: 'scenarios' must be a list of objects")
        values = {k: v for k, v in data.items() if k not in ("start", "scenarios")}
        return cls(**values, start=start, scenarios=tuple(dict(sc) for sc in scenarios))


_ROUTE_SPEC_KEYS = frozenset(
    ("route_id", "town", "start", "turns", "end_s", "seed", "min_length", "max_length", "scenarios")
)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    """A finite int or float (bools are ints in Python but not numbers here)."""
    return (_is_int(value) or isinstance(value, float)) and math.isfinite(value)


@dataclass
class Route:
    """A route on a town.

    Attributes:
        route_id: Id within its suite.
        town: Town name.
        spec: The spec it was built from.
        lanes: Lane uids followed, in order (two parallel lanes in a row = a lane change).
        spans: ``(s_start, s_end)`` of each entry of ``lanes`` [m].
        junctions: ``(junction, arm, connector)`` of every junction passed, in order.
        dense: Dense path (n, 2) [m], 1 m apart.
        dense_heading: Heading of each dense point [rad].
        dense_option: ``RouteOption`` of each dense point.
        dense_lane: Lane uid of each dense point (the target lane during a lane change).
        dense_s: Distance along the route of each dense point [m].
        sparse_index: Indices of the sparse goals into the dense path.
        scenarios: Scenario definitions (from the spec).
    """

    route_id: str
    town: str
    spec: RouteSpec
    lanes: list[int]
    spans: list[tuple[float, float]]
    junctions: list[tuple[int, str, int]]
    dense: np.ndarray
    dense_heading: np.ndarray
    dense_option: np.ndarray
    dense_lane: np.ndarray
    dense_s: np.ndarray
    sparse_index: np.ndarray
    scenarios: tuple[dict, ...] = field(default_factory=tuple)

    def junction_spans(self) -> list[tuple[int, int]]:
        """Dense index range ``(first, last)`` of each junction passed, in route order.

        A route may pass the same connector twice (looping round a block), so the ranges come
        from the runs of connector points along the dense path, not from the connector ids.
        """
        if not hasattr(self, "_junction_spans"):
            spans, k, n = [], 0, len(self.dense_lane)
            conns = [c for _j, _a, c in self.junctions]
            i = 0
            while i < n and k < len(conns):
                if self.dense_lane[i] == conns[k]:
                    j = i
                    while j + 1 < n and self.dense_lane[j + 1] == conns[k]:
                        j += 1
                    spans.append((i, j))
                    k += 1
                    i = j + 1
                else:
                    i += 1
            if len(spans) != len(conns):
                raise ValueError(
                    f"route {self.route_id}: junction connectors not found along the dense path"
                )
            self._junction_spans = spans
        return self._junction_spans

    @property
    def length(self) -> float:
        """Dense route length [m] (the L used for timeout and per-km rates)."""
        return float(self.dense_s[-1])

    @property
    def sparse(self) -> np.ndarray:
        """Sparse goals (m, 2) [m]."""
        return self.dense[self.sparse_index]

    @property
    def sparse_option(self) -> np.ndarray:
        """Road option of each sparse goal."""
        return self.dense_option[self.sparse_index]

    def public_info(self) -> dict:
        """What an agent may know of the route (as CARLA's ``set_global_plan``)."""
        return {
            "route_id": self.route_id,
            "town": self.town,
            "sparse_goals": self.sparse.tolist(),
            "sparse_commands": [int(c) for c in self.sparse_option],
            "length": self.length,
        }


# ------------------------------------------------------------------------ construction
def _road_lane_at(
    town: Town, road: int, direction: int, lane_pos: int, s: float
) -> tuple[int, float]:
    """Lane uid and lane coordinate at distance ``s`` along a road direction's lane chain."""
    chain = town.roads[road].lanes[direction][lane_pos]
    for uid in chain:
        length = town.table.length[uid]
        if s <= length or uid == chain[-1]:
            return uid, min(max(s, 0.0), length)
        s -= length
    raise AssertionError("unreachable")


def _chain_after(town: Town, uid: int) -> list[int]:
    """Road-lane chain from ``uid`` to the end of its road (inclusive)."""
    info = town.lane_info[uid]
    chain = town.roads[info.road].lanes[info.direction][info.lane_pos]
    return chain[chain.index(uid) :]


def _connector(town: Town, arm_lane: int, movement: str) -> list[int]:
    """Connectors of ``movement`` at the junction ahead of a road lane, own lane first."""
    info = town.lane_info
    end = info[_chain_after(town, arm_lane)[-1]].ends_at
    if end is None:
        return []
    j, arm = end
    cands = [
        c
        for c in town.junctions[j].connectors
        if info[c].from_arm == arm and info[c].movement == movement
    ]
    pos = info[arm_lane].lane_pos
    return sorted(cands, key=lambda c: (info[c].lane_pos != pos, info[c].lane_pos))


def _lane_sequence(
    town: Town, spec: RouteSpec
) -> tuple[list[int], list[tuple[float, float]], list[tuple[int, str, int]]]:
    """Lane uids, spans and junctions of an explicit (start + turns) route."""
    road, direction, pos, s_road = spec.start
    if not 0 <= road < len(town.roads):
        raise ValueError(f"route {spec.route_id!r}: road {road} does not exist in {town.name}")
    if pos >= town.roads[road].n_lanes or direction not in (0, 1):
        raise ValueError(
            f"route {spec.route_id!r}: no lane {pos} in direction {direction} of road {road}"
        )
    lane, s = _road_lane_at(town, road, direction, pos, s_road)
    lanes, spans, junctions = [], [], []
    info = town.lane_info
    start_s = s
    for k, letter in enumerate(spec.turns):
        movement = TURN_LETTER[letter]
        cands = _connector(town, lane, movement)
        if not cands:
            raise ValueError(
                f"route {spec.route_id!r}: no {movement} turn at junction {k + 1} of the route in {town.name}"
            )
        conn = cands[0]
        need = info[conn].lane_pos
        if info[lane].lane_pos != need:
            if not _change_lane_before(town, lane, start_s, need, lanes, spans):
                raise ValueError(
                    f"route {spec.route_id!r}: no room to change lane before junction {k + 1}"
                )
        else:
            for i, uid in enumerate(_chain_after(town, lane)):
                lanes.append(uid)
                spans.append((start_s if i == 0 else 0.0, town.table.length[uid]))
        j, arm = info[conn].junction, info[conn].from_arm
        junctions.append((j, arm, conn))
        lanes.append(conn)
        spans.append((0.0, town.table.length[conn]))
        lane = info[conn].successors[0]
        start_s = 0.0
    _final_stretch(town, lane, start_s, spec.end_s, lanes, spans)
    return lanes, spans, junctions


def _change_lane_before(
    town: Town,
    lane: int,
    start_s: float,
    need: int,
    lanes: list[int],
    spans: list[tuple[float, float]],
) -> bool:
    """Append the road from ``lane`` (at ``start_s``) to the next junction, changing lanes.

    The change to lane position ``need`` happens on the longest piece left, at least
    ``LANE_CHANGE_BEFORE_STOP`` before its end.

    Returns:
        False when that piece is too short to change lane on.
    """
    info = town.lane_info
    length = town.table.length
    chain = _chain_after(town, lane)
    target_chain = town.roads[info[lane].road].lanes[info[lane].direction][need]
    idx = max(range(len(chain)), key=lambda i: length[chain[i]] - (start_s if i == 0 else 0.0))
    for i in range(idx):
        lanes.append(chain[i])
        spans.append((start_s if i == 0 else 0.0, length[chain[i]]))
    here = chain[idx]
    s0 = start_s if idx == 0 else 0.0
    room = length[here] - s0
    if room < LANE_CHANGE_LENGTH + LANE_CHANGE_MIN_SLACK:
        return False
    s_change = s0 + max(
        LANE_CHANGE_MIN_START,
        min(
            room - LANE_CHANGE_LENGTH - LANE_CHANGE_BEFORE_STOP, room / 2.0 - LANE_CHANGE_LENGTH / 2
        ),
    )
    lanes.append(here)
    spans.append((s0, s_change))
    other = target_chain[info[here].piece]
    lanes.append(other)
    spans.append((s_change, length[other]))
    for uid in target_chain[target_chain.index(other) + 1 :]:
        lanes.append(uid)
        spans.append((0.0, length[uid]))
    return True


def _final_stretch(
    town: Town,
    lane: int,
    start_s: float,
    end_s: float,
    lanes: list[int],
    spans: list[tuple[float, float]],
) -> None:
    """Append ``end_s`` metres of the road from ``lane`` on (capped before the road's end)."""
    remaining = end_s
    chain = _chain_after(town, lane)
    for i, uid in enumerate(chain):
        s0 = start_s if i == 0 else 0.0
        length = town.table.length[uid]
        last = i == len(chain) - 1
        cap = length - ROUTE_END_BEFORE_ROAD_END if last else length
        if s0 + remaining <= cap or last:
            lanes.append(uid)
            spans.append((s0, max(s0 + MIN_FINAL_SPAN, min(s0 + remaining, cap))))
            break
        lanes.append(uid)
        spans.append((s0, length))
        remaining -= length - s0


def downsample_route(
    options: np.ndarray, dense: np.ndarray, distance: float = SPARSE_DISTANCE
) -> np.ndarray:
    """Indices of the sparse goals: each road-option change, every ``distance`` metres, the end.

    A lane change keeps only its first point (its option differs from the previous one).
    """
    keep = [0]
    travelled = 0.0
    for i in range(1, len(options)):
        travelled += float(np.hypot(*(dense[i] - dense[i - 1])))
        if options[i] != options[i - 1] or travelled >= distance or i == len(options) - 1:
            keep.append(i)
            travelled = 0.0
    return np.asarray(keep, dtype=np.int64)


def _densify(
    town: Town, lanes: list[int], spans: list[tuple[float, float]]
) -> tuple[np.ndarray, ...]:
    """Dense 1 m path, headings, options and lanes from a lane sequence."""
    table = town.table
    info = town.lane_info
    xs, ys, opts, lane_ids = [], [], [], []
    k = 0
    while k < len(lanes):
        uid = lanes[k]
        s0, s1 = spans[k]
        nxt = lanes[k + 1] if k + 1 < len(lanes) else None
        is_change = nxt is not None and nxt in (info[uid].left, info[uid].right)
        if is_change:
            # Points of this lane up to the change, then a blend into the parallel lane.
            s = np.arange(s0, s1, FINE_STEP)
            px, py, _ = table.poses(np.full(len(s), uid), s)
            xs.append(px), ys.append(py)
            (
                opts.append(np.full(len(s), RouteOption.LANEFOLLOW)),
                lane_ids.append(np.full(len(s), uid)),
            )
            n1 = s1 / table.length[uid] * table.length[nxt]
            L = min(LANE_CHANGE_LENGTH, table.length[nxt] - n1 - LANE_CHANGE_END_MARGIN)
            t = np.arange(0.0, L, FINE_STEP)
            w = t / L
            w = w * w * (3 - 2 * w)  # smoothstep
            ax, ay, _ = table.poses(np.full(len(t), uid), s1 + t)
            bx, by, _ = table.poses(np.full(len(t), nxt), n1 + t)
            xs.append((1 - w) * ax + w * bx), ys.append((1 - w) * ay + w * by)
            option = (
                RouteOption.CHANGELANELEFT if nxt == info[uid].left else RouteOption.CHANGELANERIGHT
            )
            opts.append(np.full(len(t), option)), lane_ids.append(np.full(len(t), nxt))
            spans[k + 1] = (n1 + L, spans[k + 1][1])
            k += 1
            continue
        s = np.arange(s0, s1, FINE_STEP)
        if k == len(lanes) - 1:
            s = np.append(s, s1)
        px, py, _ = table.poses(np.full(len(s), uid), s)
        xs.append(px), ys.append(py)
        option = (
            MOVEMENT_OPTION[info[uid].movement]
            if info[uid].kind == "connector"
            else RouteOption.LANEFOLLOW
        )
        opts.append(np.full(len(s), option)), lane_ids.append(np.full(len(s), uid))
        k += 1
    x, y = np.concatenate(xs), np.concatenate(ys)
    opt, lid = np.concatenate(opts), np.concatenate(lane_ids)
    pts = np.stack([x, y], axis=1)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-6])
    pts, opt, lid = pts[keep], opt[keep], lid[keep]
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    # Resample at 1 m along the fine polyline.
    s_out = np.arange(0.0, cum[-1], DENSE_SPACING)
    s_out = np.append(s_out, cum[-1]) if cum[-1] - s_out[-1] > DENSE_END_TOLERANCE else s_out
    dx = np.interp(s_out, cum, pts[:, 0])
    dy = np.interp(s_out, cum, pts[:, 1])
    idx = np.clip(np.searchsorted(cum, s_out, side="right") - 1, 0, len(cum) - 1)
    dense = np.stack([dx, dy], axis=1)
    d = np.gradient(dense, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    dense_s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    return dense, heading, opt[idx].astype(np.int64), lid[idx].astype(np.int64), dense_s


def build_route(town: Town, spec: RouteSpec) -> Route:
    """Build a route on a town from its spec.

    Raises:
        ValueError: If the spec does not fit the town (no such road, no such turn, ...).
    """
    if spec.town != town.name:
        raise ValueError(f"route {spec.route_id!r} is for {spec.town}, not {town.name}")
    if spec.seed is not None:
        spec = random_route_spec(town, spec)
    lanes, spans, junctions = _lane_sequence(town, spec)
    dense, heading, option, lane_ids, dense_s = _densify(town, lanes, list(spans))
    sparse = downsample_route(option, dense)
    return Route(
        route_id=spec.route_id,
        town=town.name,
        spec=spec,
        lanes=lanes,
        spans=spans,
        junctions=junctions,
        dense=dense,
        dense_heading=heading,
        dense_option=option,
        dense_lane=lane_ids,
        dense_s=dense_s,
        sparse_index=sparse,
        scenarios=spec.scenarios,
    )


def _random_turns(
    town: Town, spec: RouteSpec, rng: np.random.Generator, lane: int, length: float
) -> tuple[str, float, float]:
    """Draw a movement at each junction from the end of ``lane`` until ``min_length`` is reached.

    Args:
        town: The town.
        spec: The seeded spec (``min_length``, ``max_length``).
        rng: The route generator.
        lane: The start road's last lane.
        length: Route length up to the end of ``lane`` [m].

    Returns:
        The turn letters, ``end_s`` (trimmed towards ``max_length``) and the route's length [m].
    """
    info = town.lane_info
    turns = ""
    end_s = RANDOM_END_S
    for _junction in range(RANDOM_ROUTE_MAX_JUNCTIONS):
        if length >= spec.min_length:
            break
        end = info[lane].ends_at
        moves = sorted(
            {
                info[c].movement
                for c in town.junctions[end[0]].connectors
                if info[c].from_arm == end[1]
            }
        )
        move = moves[int(rng.integers(len(moves)))]
        letter = {"left": "L", "right": "R", "straight": "S"}[move]
        conns = _connector(town, lane, move)
        # A turn from another lane needs room to change lanes on the road before it.
        if (
            info[conns[0]].lane_pos != info[lane].lane_pos
            and sum(town.table.length[u] for u in _chain_after(town, lane))
            < RANDOM_LANE_CHANGE_ROAD
        ):
            continue
        turns += letter
        exit_lane = info[conns[0]].successors[0]
        nxt_chain = _chain_after(town, exit_lane)
        length += town.table.length[conns[0]] + sum(town.table.length[u] for u in nxt_chain)
        lane = nxt_chain[-1]
        if length >= spec.min_length:
            over = length - spec.max_length
            exit_len = sum(town.table.length[u] for u in nxt_chain)
            end_max = exit_len - ROUTE_END_BEFORE_ROAD_END
            end_s = float(np.clip(end_max - max(over, 0.0), RANDOM_MIN_END_S, end_max))
            length -= exit_len - end_s
    return turns, end_s, length


def random_route_spec(town: Town, spec: RouteSpec) -> RouteSpec:
    """Turn a seeded spec into an explicit one: a random start and random turns.

    The walk draws a road lane, then a movement at each junction (all movements the junction
    offers), until the route length falls in ``[min_length, max_length]``.
    """
    rng = np.random.default_rng(spec.seed)
    for _attempt in range(RANDOM_ROUTE_ATTEMPTS):
        road = int(rng.integers(len(town.roads)))
        r = town.roads[road]
        direction = int(rng.integers(2))
        pos = int(rng.integers(r.n_lanes))
        chain = r.lanes[direction][pos]
        road_len = sum(town.table.length[u] for u in chain)
        if road_len < RANDOM_START_MIN_ROAD:
            continue
        s = float(
            rng.uniform(
                RANDOM_START_MIN_S,
                max(RANDOM_START_MIN_S_HI, road_len - RANDOM_START_END_MARGIN),
            )
        )
        turns, end_s, length = _random_turns(town, spec, rng, chain[-1], road_len - s)
        lo, hi = RANDOM_LENGTH_SLACK
        if not turns or not spec.min_length * lo <= length <= spec.max_length * hi:
            continue
        explicit = RouteSpec(
            route_id=spec.route_id,
            town=spec.town,
            start=(road, direction, pos, s),
            turns=turns,
            end_s=end_s,
            scenarios=spec.scenarios,
        )
        try:
            _lane_sequence(town, explicit)
        except ValueError:
            continue
        return explicit
    raise ValueError(
        f"could not draw a random route of {spec.min_length}-{spec.max_length} m in {town.name}"
    )
