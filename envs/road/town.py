"""Procedural towns: street grid, junction geometry and control, sidewalks, crosswalks and props.

A town is generated deterministically from a :class:`TownSpec` (a seed and parameters) by
:func:`build_town`. The street network is a jittered grid of two-way streets with 1–2 lanes per
direction closed by a ring road whose corners are curves. Every grid node on the ring's sides and
inside is a junction (T or four-way); removing some interior street segments turns four-way
junctions into T-junctions. Each junction gets one control type:

* ``signal``: traffic lights with a phase plan (green / yellow / all-red), one signal head per
  approach, pedestrian walk phases on the crosswalks parallel to the green flow;
* ``all_way_stop``: a stop sign on every approach;
* ``two_way_stop``: stop signs on the minor road only;
* ``priority``: the minor road yields to the major road (no stop);
* ``priority_right``: uncontrolled, yield to traffic from the right.

Lanes are highway-env lanes (``StraightLane``, ``CircularLane``) plus :class:`TurnLane` for turns,
registered in a highway-env ``RoadNetwork``. Node names: ``j{J}{arm}i`` is the stop line of arm
``arm`` of junction ``J`` (end of incoming lanes), ``j{J}{arm}o`` the start of its outgoing lanes,
``r{R}{d}p{k}`` an intermediate node of road ``R`` in direction ``d``. Lane ids on a road count
from the centre line (0 = inner lane) to the curb. Straight connectors keep every lane of their
road (lane k to lane k); a turn is one connector lane, from the curb lane (right turns) or the
inner lane (left turns) into the same side of the exit. Dual turns from lanes shared with
straight traffic would cross the neighbouring straight movement inside the junction, and the
traffic logic follows explicit lane successors (``LaneInfo.successors``), so it does not rely on
highway-env's lane ids staying constant from one edge to the next.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np
from highway_env.road.lane import AbstractLane, LineType, StraightLane
from highway_env.road.road import RoadNetwork

from pcsg_bench.envs.road.frame import circular_lane
from pcsg_bench.envs.road.lanes import LaneTable, TurnLane

__all__ = [
    "ARM_DIRECTIONS",
    "CONTROL_KINDS",
    "Arm",
    "Crosswalk",
    "Junction",
    "LaneInfo",
    "PedEdge",
    "Road",
    "Town",
    "TownSpec",
    "build_town",
]

CONTROL_KINDS = ("signal", "all_way_stop", "two_way_stop", "priority", "priority_right")
ARM_DIRECTIONS: dict[str, tuple[float, float]] = {
    "E": (1.0, 0.0),
    "N": (0.0, 1.0),
    "W": (-1.0, 0.0),
    "S": (0.0, -1.0),
}
OPPOSITE = {"E": "W", "W": "E", "N": "S", "S": "N"}
CCW_NEXT = {"E": "N", "N": "W", "W": "S", "S": "E"}

CROSSWALK_WIDTH = 3.0  # [m] along the arm
CORNER_MARGIN = 2.0  # [m] between the crossing carriageway and the crosswalk
STOP_LINE_GAP = 1.0  # [m] between the crosswalk and the stop line
CONFLICT_DISTANCE = 2.8  # [m] centre-line distance under which two connectors conflict


@dataclass(frozen=True)
class TownSpec:
    """Parameters of a procedural town (all lengths in metres).

    Attributes:
        name: Town name.
        seed: Seed of the town generator (layout, lane counts, controls, props).
        columns: Grid nodes along x (>= 3); the outer ones form the ring road.
        rows: Grid nodes along y (>= 3).
        block_min: Shortest distance between neighbouring grid lines [m].
        block_max: Longest distance between neighbouring grid lines [m].
        lane_width: Lane width [m].
        two_lane_fraction: Fraction of interior streets with 2 lanes per direction.
        ring_lanes: Lanes per direction on the ring road (1 or 2).
        removed_fraction: Fraction of interior street segments removed (creates T-junctions).
        corner_radius: Centre-line radius of the ring road's corner curves [m].
        control_weights: Relative frequency of each junction control, in ``CONTROL_KINDS`` order.
        require_all_controls: Guarantee that every control type occurs at least once.
        speed_limit: Speed limit of every lane [m/s].
        sidewalk_width: Sidewalk width [m].
        parking_fraction: Fraction of streets with a parking strip on both sides.
        parking_width: Width of a parking strip [m].
        parked_car_density: Parked cars per metre of parking strip.
        building_height_min: Lowest building [m].
        building_height_max: Tallest building [m].
        lamp_spacing: Distance between street lamps along sidewalks [m] (0 disables lamps).
        green_min: Shortest green phase [s].
        green_max: Longest green phase [s].
        yellow: Yellow phase [s].
        all_red: All-red clearance phase [s].
    """

    name: str = "custom"
    seed: int = 0
    columns: int = 4
    rows: int = 4
    block_min: float = 90.0
    block_max: float = 150.0
    lane_width: float = 3.5
    two_lane_fraction: float = 0.3
    ring_lanes: int = 1
    removed_fraction: float = 0.15
    corner_radius: float = 24.0
    control_weights: tuple[float, float, float, float, float] = (0.4, 0.2, 0.2, 0.1, 0.1)
    require_all_controls: bool = False
    speed_limit: float = 11.0
    sidewalk_width: float = 3.0
    parking_fraction: float = 0.3
    parking_width: float = 2.5
    parked_car_density: float = 0.04
    building_height_min: float = 6.0
    building_height_max: float = 30.0
    lamp_spacing: float = 30.0
    green_min: float = 20.0
    green_max: float = 30.0
    yellow: float = 3.0
    all_red: float = 2.0

    def __post_init__(self) -> None:
        if self.columns < 3 or self.rows < 3:
            raise ValueError(
                "TownSpec needs columns >= 3 and rows >= 3 (the ring road and one inner line)"
            )
        if not 0 < self.block_min <= self.block_max:
            raise ValueError("TownSpec needs 0 < block_min <= block_max")
        if self.block_min < 2 * self.corner_radius + 40.0:
            raise ValueError("TownSpec.block_min must leave room for the ring's corner curves")
        if not 2.5 <= self.lane_width <= 5.0:
            raise ValueError("TownSpec.lane_width must be in [2.5, 5] m")
        if self.ring_lanes not in (1, 2):
            raise ValueError("TownSpec.ring_lanes must be 1 or 2")
        for name in ("two_lane_fraction", "removed_fraction", "parking_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"TownSpec.{name} must be in [0, 1]")
        if len(self.control_weights) != len(CONTROL_KINDS) or min(self.control_weights) < 0:
            raise ValueError(
                f"TownSpec.control_weights needs {len(CONTROL_KINDS)} non-negative weights"
            )
        if sum(self.control_weights) <= 0:
            raise ValueError("TownSpec.control_weights must not all be zero")
        if self.corner_radius <= 2 * 2 * self.lane_width + self.sidewalk_width:
            raise ValueError("TownSpec.corner_radius is too small for the ring road's width")
        if (
            self.green_min <= 0
            or self.green_max < self.green_min
            or self.yellow <= 0
            or self.all_red < 0
        ):
            raise ValueError("TownSpec signal timings must be positive with green_min <= green_max")
        if self.building_height_min <= 0 or self.building_height_max < self.building_height_min:
            raise ValueError("TownSpec building heights must be positive and ordered")

    def to_dict(self) -> dict:
        """JSON-serialisable form (:meth:`from_dict` gives the spec back)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TownSpec:
        """The spec of a :meth:`to_dict` dict (e.g. read back from JSON).

        Missing keys take their defaults; lists become tuples (``control_weights``).

        Raises:
            ValueError: Not a dict, an unknown key, a value of the wrong type, or a spec that
                fails validation (one line naming the field).
        """
        if not isinstance(data, dict):
            raise ValueError(f"a town spec must be a JSON object, got {type(data).__name__}")
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown town spec keys {unknown}")
        values = {}
        for key, value in data.items():
            # Annotations are strings (postponed evaluation): "int", "float", "bool", ...
            kind = known[key].type
            if kind == "str":
                ok = isinstance(value, str)
            elif kind == "bool":
                ok = isinstance(value, bool)
            elif kind == "int":
                ok = isinstance(value, int) and not isinstance(value, bool)
            elif kind == "float":
                ok = _is_number(value)
            else:  # control_weights: a sequence of numbers
                ok = isinstance(value, (list, tuple)) and all(_is_number(v) for v in value)
                value = tuple(value) if ok else value
            if not ok:
                raise ValueError(f"town spec {key!r} has the wrong type: {value!r}")
            values[key] = value
        return cls(**values)


def _is_number(value: object) -> bool:
    """A finite int or float (JSON numbers; bools are ints in Python but not numbers here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


@dataclass
class LaneInfo:
    """Topology and role of one lane (uid = index in ``Town.lanes``).

    Attributes:
        uid: Lane uid.
        index: highway-env lane index ``(from, to, id)``.
        kind: ``"road"`` or ``"connector"`` (inside a junction).
        road: Road id for road lanes, else -1.
        direction: Road direction (0: from ``Road.ends[0]`` to ``ends[1]``, 1: back), or -1.
        piece: Index of the road piece along the direction (straights and curves), or -1.
        junction: Junction id for connectors, else -1.
        lane_pos: Position across the road: 0 next to the centre line.
        n_lanes: Lanes in this direction on this road.
        successors: Lanes that may follow this one.
        predecessors: Lanes that may precede this one.
        left: Parallel lane to the left in the same direction (lane changes), if any.
        right: Parallel lane to the right, if any.
        ends_at: ``(junction, arm)`` when the lane ends at that arm's stop line.
        starts_at: ``(junction, arm)`` when the lane leaves a junction through that arm.
        movement: Connectors: ``"left"``, ``"right"`` or ``"straight"``.
        from_arm: Connectors: the approach arm.
        to_arm: Connectors: the exit arm.
    """

    uid: int
    index: tuple[str, str, int]
    kind: str
    road: int = -1
    direction: int = -1
    piece: int = -1
    junction: int = -1
    lane_pos: int = 0
    n_lanes: int = 1
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)
    left: int | None = None
    right: int | None = None
    ends_at: tuple[int, str] | None = None
    starts_at: tuple[int, str] | None = None
    movement: str | None = None
    from_arm: str | None = None
    to_arm: str | None = None


@dataclass
class Crosswalk:
    """A zebra crossing across one junction arm.

    Attributes:
        id: Crosswalk id (index in ``Town.crosswalks``).
        junction: Junction id.
        arm: Arm name.
        polygon: Carriageway part of the crossing (4, 2) [m].
        ends: Centre-line end points on the two sidewalks (2, 2) [m].
        length: Walking distance between the ends [m].
    """

    id: int
    junction: int
    arm: str
    polygon: np.ndarray
    ends: np.ndarray
    length: float


@dataclass
class Arm:
    """One approach/exit of a junction.

    Attributes:
        junction: Junction id.
        name: ``"E"``, ``"N"``, ``"W"`` or ``"S"`` (direction from the junction centre).
        road: Road id.
        n_lanes: Lanes per direction.
        curb: Distance from the street's centre line to its curb, parking strip included [m].
        in_lanes: Incoming road lanes ending at the stop line, by lane position.
        out_lanes: Outgoing road lanes, by lane position.
        stop_line: Stop line across the incoming lanes, centre line to curb (2, 2) [m].
        crosswalk: Crosswalk id across this arm.
        major: Whether the arm belongs to the major road (two-way stop and priority junctions).
        stop_sign: Stop sign post position (x, y) if this approach is stop-controlled.
        signal_head: Lit head position (x, y, z) if the junction is signalised.
        signal_pole: Signal pole position (x, y) if signalised.
    """

    junction: int
    name: str
    road: int
    n_lanes: int
    curb: float
    in_lanes: list[int] = field(default_factory=list)
    out_lanes: list[int] = field(default_factory=list)
    stop_line: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    crosswalk: int = -1
    major: bool = False
    stop_sign: tuple[float, float] | None = None
    signal_head: tuple[float, float, float] | None = None
    signal_pole: tuple[float, float] | None = None

    @property
    def stop_controlled(self) -> bool:
        """Whether vehicles on this approach must stop (stop sign)."""
        return self.stop_sign is not None


@dataclass
class Conflict:
    """Where two connectors of a junction come closer than a vehicle's width.

    Attributes:
        other: The other connector's uid.
        start: Start of the zone along this connector [m].
        end: End of the zone along this connector [m].
        other_start: Start of the zone along the other connector [m].
        other_end: End of the zone along the other connector [m].
        kind: ``"cross"``, ``"merge"`` (same exit lane) or ``"diverge"`` (same entry lane).
    """

    other: int
    start: float
    end: float
    other_start: float
    other_end: float
    kind: str


@dataclass
class Junction:
    """A junction and its control.

    Attributes:
        id: Junction id.
        center: Centre (x, y) [m].
        arms: Arms by name.
        control: One of ``CONTROL_KINDS``.
        half_x: Half-width of the north-south street's carriageway [m] (box half-size along x).
        half_y: Half-width of the east-west street's carriageway [m].
        r_crosswalk: Distance from the centre to the crosswalks' inner edge [m].
        r_stop: Distance from the centre to the stop lines [m].
        connectors: Connector lane uids.
        conflicts: Per connector, its conflict zones with other connectors.
        crossings: Per connector, ``(crosswalk id, s_start, s_end)`` where it crosses a crosswalk.
        phases: Signalised: arms with green in each phase.
        green: Signalised: green duration of each phase [s].
        yellow: Yellow duration [s].
        all_red: All-red duration [s].
    """

    id: int
    center: tuple[float, float]
    arms: dict[str, Arm]
    control: str
    half_x: float
    half_y: float
    r_crosswalk: float
    r_stop: float
    connectors: list[int] = field(default_factory=list)
    conflicts: dict[int, list[Conflict]] = field(default_factory=dict)
    crossings: dict[int, list[tuple[int, float, float]]] = field(default_factory=dict)
    phases: list[tuple[str, ...]] = field(default_factory=list)
    green: list[float] = field(default_factory=list)
    yellow: float = 3.0
    all_red: float = 2.0

    @property
    def cycle(self) -> float:
        """Signal cycle length [s] (0 for unsignalised junctions)."""
        return sum(self.green) + len(self.green) * (self.yellow + self.all_red)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether a point lies inside the junction's square (stop lines included)."""
        r = self.r_stop + margin
        return abs(x - self.center[0]) <= r and abs(y - self.center[1]) <= r


@dataclass
class Road:
    """A two-way street between two junction arms.

    Attributes:
        id: Road id.
        ends: ``((junction, arm), (junction, arm))``; direction 0 runs from ``ends[0]`` to ``ends[1]``.
        n_lanes: Lanes per direction.
        curb: Distance from the centre line to the curb (parking strip included) [m].
        parking: Whether the road has parking strips.
        centerline: Centre line from ``ends[0]``'s stop line to ``ends[1]``'s (n, 2) [m].
        lanes: ``lanes[direction][lane_pos]`` = the lane uids of each piece, in order.
    """

    id: int
    ends: tuple[tuple[int, str], tuple[int, str]]
    n_lanes: int
    curb: float
    parking: bool
    centerline: np.ndarray
    lanes: list[list[list[int]]]

    @property
    def length(self) -> float:
        """Centre-line length [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.centerline, axis=0), axis=1)))


@dataclass
class PedEdge:
    """An edge of the pedestrian network (a sidewalk stretch or a crosswalk).

    Attributes:
        id: Edge id.
        a: Start node id.
        b: End node id.
        points: Polyline from node ``a`` to node ``b`` (n, 2) [m].
        kind: ``"sidewalk"`` or ``"crosswalk"``.
        crosswalk: Crosswalk id for crosswalk edges, else -1.
    """

    id: int
    a: int
    b: int
    points: np.ndarray
    kind: str
    crosswalk: int = -1

    @property
    def length(self) -> float:
        """Polyline length [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


@dataclass(eq=False)
class Town:
    """A built town: road network, lanes, junctions, pedestrian network and static props.

    Attributes:
        spec: The parameters it was built from.
        network: highway-env road network holding every lane.
        lanes: Lanes by uid.
        lane_info: Topology per lane uid.
        table: Sampled lane geometry and spatial index.
        junctions: Junctions by id.
        roads: Roads by id.
        crosswalks: Crosswalks by id.
        ped_nodes: Pedestrian network node positions (n, 2) [m].
        ped_edges: Pedestrian network edges.
        ped_adjacency: Per node, the incident edge ids.
        sidewalks: Sidewalk/verge polygons (each (n, 2)) for rendering [m].
        parking_strips: Parking strip polygons [m].
        buildings: (n, 6) rows ``cx, cy, half_length, half_width, yaw, height`` [m, rad].
        poles: (n, 4) rows ``x, y, radius, height`` (lamps, signal poles, sign posts) [m].
        parked_cars: (n, 5) rows ``cx, cy, half_length, half_width, yaw`` [m, rad].
        bounds: ``(xmin, ymin, xmax, ymax)`` of everything built [m].
    """

    spec: TownSpec
    network: RoadNetwork
    lanes: list[AbstractLane]
    lane_info: list[LaneInfo]
    table: LaneTable
    junctions: list[Junction]
    roads: list[Road]
    crosswalks: list[Crosswalk]
    ped_nodes: np.ndarray
    ped_edges: list[PedEdge]
    ped_adjacency: list[list[int]]
    sidewalks: list[np.ndarray]
    parking_strips: list[np.ndarray]
    buildings: np.ndarray
    poles: np.ndarray
    parked_cars: np.ndarray
    bounds: tuple[float, float, float, float]

    @property
    def name(self) -> str:
        """Town name."""
        return self.spec.name

    def lane_index(self, uid: int) -> tuple[str, str, int]:
        """highway-env index of a lane uid."""
        return self.lane_info[uid].index

    def road_lanes(self) -> list[int]:
        """Uids of every non-junction lane."""
        return [info.uid for info in self.lane_info if info.kind == "road"]

    def total_lane_length(self) -> float:
        """Sum of all road-lane lengths [m] (junction connectors excluded)."""
        return float(sum(self.table.length[u] for u in self.road_lanes()))


# ----------------------------------------------------------------------------------- helpers
def _right(d: tuple[float, float]) -> tuple[float, float]:
    return (d[1], -d[0])


def _left(d: tuple[float, float]) -> tuple[float, float]:
    return (-d[1], d[0])


def _add(p, q, k: float = 1.0) -> tuple[float, float]:
    return (p[0] + k * q[0], p[1] + k * q[1])


def _heading(d: tuple[float, float]) -> float:
    return math.atan2(d[1], d[0])


def _offset_polyline(points: np.ndarray, offset: float) -> np.ndarray:
    """Offset a polyline to its left by ``offset`` (negative = right), using vertex normals."""
    d = np.gradient(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return points + offset * normal


def _band_polygon(points: np.ndarray, left: float, right: float) -> np.ndarray:
    """Polygon covering lateral offsets [-right, +left] around a polyline."""
    return np.concatenate([_offset_polyline(points, left), _offset_polyline(points, -right)[::-1]])


class _Builder:
    """Stateful helper that builds one :class:`Town` (kept private: use :func:`build_town`)."""

    def __init__(self, spec: TownSpec) -> None:
        self.spec = spec
        self.rng = np.random.default_rng(spec.seed)
        self.network = RoadNetwork()
        self.lanes: list[AbstractLane] = []
        self.info: list[LaneInfo] = []
        self.junctions: list[Junction] = []
        self.roads: list[Road] = []
        self.node_junction: dict[tuple[int, int], int] = {}

    # ------------------------------------------------------------------------ layout
    def layout(self) -> None:
        s, rng = self.spec, self.rng
        self.xs = np.concatenate(
            [[0.0], np.cumsum(rng.uniform(s.block_min, s.block_max, s.columns - 1))]
        )
        self.ys = np.concatenate(
            [[0.0], np.cumsum(rng.uniform(s.block_min, s.block_max, s.rows - 1))]
        )
        interior_v = rng.random(s.columns) < s.two_lane_fraction
        interior_h = rng.random(s.rows) < s.two_lane_fraction
        self.n_v = [
            s.ring_lanes if i in (0, s.columns - 1) else (2 if interior_v[i] else 1)
            for i in range(s.columns)
        ]
        self.n_h = [
            s.ring_lanes if j in (0, s.rows - 1) else (2 if interior_h[j] else 1)
            for j in range(s.rows)
        ]
        park_v = rng.random(s.columns) < s.parking_fraction
        park_h = rng.random(s.rows) < s.parking_fraction
        # The ring road gets no parking: its corner curves are tight enough already.
        self.park_v = [bool(park_v[i]) and 0 < i < s.columns - 1 for i in range(s.columns)]
        self.park_h = [bool(park_h[j]) and 0 < j < s.rows - 1 for j in range(s.rows)]
        # Grid edges: ((i, j), (i2, j2)) for neighbouring nodes.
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

        def interior(n: tuple[int, int]) -> bool:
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
        self.edges = edges
        self.corners = {(0, 0), (s.columns - 1, 0), (0, s.rows - 1), (s.columns - 1, s.rows - 1)}

    def node_pos(self, n: tuple[int, int]) -> tuple[float, float]:
        return (float(self.xs[n[0]]), float(self.ys[n[1]]))

    def neighbours(self, n: tuple[int, int]) -> dict[str, tuple[int, int]]:
        out = {}
        i, j = n
        for name, (dx, dy) in ARM_DIRECTIONS.items():
            m = (i + int(dx), j + int(dy))
            if (n, m) in self.edges or (m, n) in self.edges:
                out[name] = m
        return out

    def street_lanes(self, n: tuple[int, int], arm: str) -> tuple[int, float]:
        """(lanes per direction, curb offset) of the street leaving node ``n`` through ``arm``."""
        w = self.spec.lane_width
        if arm in ("E", "W"):
            lanes, park = self.n_h[n[1]], self.park_h[n[1]]
        else:
            lanes, park = self.n_v[n[0]], self.park_v[n[0]]
        return lanes, lanes * w + (self.spec.parking_width if park else 0.0)

    # --------------------------------------------------------------------- junctions
    def make_junctions(self) -> None:
        s, rng = self.spec, self.rng
        nodes = sorted(
            (i, j) for i in range(s.columns) for j in range(s.rows) if (i, j) not in self.corners
        )
        weights = np.asarray(s.control_weights, dtype=float)
        weights /= weights.sum()
        controls = [
            CONTROL_KINDS[k] for k in rng.choice(len(CONTROL_KINDS), size=len(nodes), p=weights)
        ]
        if s.require_all_controls:
            missing = [c for c in CONTROL_KINDS if c not in controls]
            order = rng.permutation(len(nodes))
            # A missing control goes to a junction whose control occurs elsewhere too: taking
            # a town's only junction of a kind would lose that kind. With the same draw, towns
            # that had every control this way before are unchanged.
            for k in order:
                if not missing:
                    break
                if controls.count(controls[k]) > 1:
                    controls[k] = missing.pop(0)
        for jid, (n, control) in enumerate(zip(nodes, controls, strict=True)):
            arms_n = self.neighbours(n)
            nv, cv = self.street_lanes(n, "N")
            nh, ch = self.street_lanes(n, "E")
            half_x, half_y = nv * s.lane_width, nh * s.lane_width
            r_cw = max(cv, ch) + CORNER_MARGIN
            r_stop = r_cw + CROSSWALK_WIDTH + STOP_LINE_GAP
            arms = {}
            for name in arms_n:
                n_l, curb = self.street_lanes(n, name)
                arms[name] = Arm(junction=jid, name=name, road=-1, n_lanes=n_l, curb=curb)
            junction = Junction(
                id=jid,
                center=self.node_pos(n),
                arms=arms,
                control=control,
                half_x=half_x,
                half_y=half_y,
                r_crosswalk=r_cw,
                r_stop=r_stop,
                yellow=s.yellow,
                all_red=s.all_red,
            )
            self._assign_control(junction, rng)
            self.junctions.append(junction)
            self.node_junction[n] = jid

    def _assign_control(self, j: Junction, rng: np.random.Generator) -> None:
        names = list(j.arms)
        pairs = [p for p in (("E", "W"), ("N", "S")) if p[0] in j.arms and p[1] in j.arms]
        if len(names) == 3:
            through = pairs[0]
        else:
            lanes = {p: j.arms[p[0]].n_lanes for p in pairs}
            best = max(lanes.values())
            top = [p for p in pairs if lanes[p] == best]
            through = top[int(rng.integers(len(top)))]
        for name in through:
            j.arms[name].major = True
        if j.control == "signal":
            minor = tuple(a for a in names if a not in through)
            j.phases = [tuple(through), minor] if rng.random() < 0.5 else [minor, tuple(through)]
            j.green = [
                float(rng.uniform(self.spec.green_min, self.spec.green_max)) for _ in j.phases
            ]

    # -------------------------------------------------------------------------- lanes
    def add_lane(self, frm: str, to: str, lane: AbstractLane, info: LaneInfo) -> int:
        uid = len(self.lanes)
        lane_id = len(self.network.graph.get(frm, {}).get(to, []))
        self.network.add_lane(frm, to, lane)
        info.uid = uid
        info.index = (frm, to, lane_id)
        self.lanes.append(lane)
        self.info.append(info)
        return uid

    def make_roads(self) -> None:
        """Walk from every junction arm to the next junction and lay the road's lanes."""
        seen = set()
        for j in self.junctions:
            n0 = self._node_of(j.id)
            for arm in j.arms:
                if (j.id, arm) in seen:
                    continue
                path = [n0]
                prev, cur, _d = n0, self.neighbours(n0)[arm], arm
                while cur not in self.node_junction:
                    path.append(cur)
                    nxt = {k: v for k, v in self.neighbours(cur).items() if v != prev}
                    (_d, nn) = next(iter(nxt.items()))
                    prev, cur = cur, nn
                path.append(cur)
                end_j = self.node_junction[cur]
                end_arm = next(k for k, v in self.neighbours(cur).items() if v == prev)
                seen.add((j.id, arm))
                seen.add((end_j, end_arm))
                self._lay_road(j.id, arm, end_j, end_arm, path)

    def _node_of(self, jid: int) -> tuple[int, int]:
        return next(n for n, k in self.node_junction.items() if k == jid)

    def _lay_road(
        self, ja: int, arm_a: str, jb: int, arm_b: str, path: list[tuple[int, int]]
    ) -> None:
        s = self.spec
        w = s.lane_width
        J0, J1 = self.junctions[ja], self.junctions[jb]
        n_lanes, curb = J0.arms[arm_a].n_lanes, J0.arms[arm_a].curb
        parking = curb > n_lanes * w + 1e-9
        # Centre-line pieces from arm_a's stop line to arm_b's stop line.
        start = _add(J0.center, ARM_DIRECTIONS[arm_a], J0.r_stop)
        end = _add(J1.center, ARM_DIRECTIONS[arm_b], J1.r_stop)
        pieces: list[tuple] = []  # ("line", p, q) | ("arc", center, radius, phase0, sweep)
        cursor = start
        for k in range(1, len(path) - 1):
            corner = self.node_pos(path[k])
            d_in = np.sign(np.subtract(corner, self.node_pos(path[k - 1])))
            d_out = np.sign(np.subtract(self.node_pos(path[k + 1]), corner))
            d_in, d_out = (float(d_in[0]), float(d_in[1])), (float(d_out[0]), float(d_out[1]))
            R = s.corner_radius
            t1 = _add(corner, d_in, -R)
            t2 = _add(corner, d_out, R)
            turn = d_in[0] * d_out[1] - d_in[1] * d_out[0]  # > 0: left
            normal = _left(d_in) if turn > 0 else _right(d_in)
            c = _add(t1, normal, R)
            phase0 = math.atan2(t1[1] - c[1], t1[0] - c[0])
            pieces.append(("line", cursor, t1))
            pieces.append(("arc", c, R, phase0, math.copysign(math.pi / 2, turn)))
            cursor = t2
        pieces.append(("line", cursor, end))
        rid = len(self.roads)
        # Dense centre line, for rendering and sidewalks.
        pts = []
        for p in pieces:
            if p[0] == "line":
                L = math.dist(p[1], p[2])
                t = np.linspace(0.0, 1.0, max(2, int(L / 2.0) + 1))
                pts.append(np.outer(1 - t, p[1]) + np.outer(t, p[2]))
            else:
                _, c, R, ph, sw = p
                a = ph + np.linspace(0.0, sw, 24)
                pts.append(np.stack([c[0] + R * np.cos(a), c[1] + R * np.sin(a)], axis=1))
        centerline = np.concatenate([pts[0]] + [q[1:] for q in pts[1:]])
        road = Road(
            id=rid,
            ends=((ja, arm_a), (jb, arm_b)),
            n_lanes=n_lanes,
            curb=curb,
            parking=parking,
            centerline=centerline,
            lanes=[[], []],
        )
        self.roads.append(road)
        J0.arms[arm_a].road = rid
        J1.arms[arm_b].road = rid
        for direction in (0, 1):
            seq = pieces if direction == 0 else [self._reverse_piece(p) for p in reversed(pieces)]
            src = (ja, arm_a) if direction == 0 else (jb, arm_b)
            dst = (jb, arm_b) if direction == 0 else (ja, arm_a)
            nodes = (
                [f"j{src[0]}{src[1]}o"]
                + [f"r{rid}d{direction}p{k}" for k in range(1, len(seq))]
                + [f"j{dst[0]}{dst[1]}i"]
            )
            per_lane: list[list[int]] = [[] for _ in range(n_lanes)]
            for k, piece in enumerate(seq):
                for pos in range(n_lanes):
                    off = (pos + 0.5) * w  # to the right of travel
                    lane = self._piece_lane(piece, off)
                    info = LaneInfo(
                        uid=-1,
                        index=("", "", 0),
                        kind="road",
                        road=rid,
                        direction=direction,
                        piece=k,
                        lane_pos=pos,
                        n_lanes=n_lanes,
                    )
                    if k == 0:
                        info.starts_at = src
                    if k == len(seq) - 1:
                        info.ends_at = dst
                    uid = self.add_lane(nodes[k], nodes[k + 1], lane, info)
                    per_lane[pos].append(uid)
            for pos in range(n_lanes):
                chain = per_lane[pos]
                for a, b in itertools.pairwise(chain):
                    self.info[a].successors.append(b)
                    self.info[b].predecessors.append(a)
            for k in range(len(seq)):
                for pos in range(n_lanes):
                    uid = per_lane[pos][k]
                    if pos > 0:
                        self.info[uid].left = per_lane[pos - 1][k]
                    if pos + 1 < n_lanes:
                        self.info[uid].right = per_lane[pos + 1][k]
            road.lanes[direction] = per_lane
            dst_arm = self.junctions[dst[0]].arms[dst[1]]
            src_arm = self.junctions[src[0]].arms[src[1]]
            dst_arm.in_lanes = [chain[-1] for chain in per_lane]
            src_arm.out_lanes = [chain[0] for chain in per_lane]

    @staticmethod
    def _reverse_piece(p: tuple) -> tuple:
        if p[0] == "line":
            return ("line", p[2], p[1])
        _, c, R, ph, sw = p
        return ("arc", c, R, ph + sw, -sw)

    def _piece_lane(self, piece: tuple, off_right: float) -> AbstractLane:
        s = self.spec
        if piece[0] == "line":
            p, q = piece[1], piece[2]
            d = np.subtract(q, p) / math.dist(p, q)
            r = (d[1], -d[0])
            return StraightLane(
                _add(p, r, off_right),
                _add(q, r, off_right),
                width=s.lane_width,
                line_types=(LineType.NONE, LineType.NONE),
                speed_limit=s.speed_limit,
            )
        _, c, R, ph, sw = piece
        # A left (counter-clockwise) curve has its right side outside, a right curve inside.
        radius = R + off_right if sw > 0 else R - off_right
        return circular_lane(c, radius, ph, sw, s.lane_width, s.speed_limit)

    def make_connectors(self) -> None:
        w = self.spec.lane_width
        for j in self.junctions:
            for a, arm_a in j.arms.items():
                ua = ARM_DIRECTIONS[a]
                h_in = _heading((-ua[0], -ua[1]))
                for b, arm_b in j.arms.items():
                    if b == a:
                        continue
                    ub = ARM_DIRECTIONS[b]
                    h_out = _heading(ub)
                    if b == OPPOSITE[a]:
                        movement = "straight"
                    else:
                        cross = -ua[0] * ub[1] + ua[1] * ub[0]
                        movement = "left" if cross > 0 else "right"
                    # Straight movements keep every lane; a turn is one lane, from the curb lane
                    # (right) or the inner lane (left) into the same side of the exit, so no
                    # turn crosses a straight movement of its own approach.
                    if movement == "straight":
                        pairs = [(k, k) for k in range(min(arm_a.n_lanes, arm_b.n_lanes))]
                    elif movement == "right":
                        pairs = [(arm_a.n_lanes - 1, arm_b.n_lanes - 1)]
                    else:
                        pairs = [(0, 0)]
                    for ka, kb in pairs:
                        A = _add(
                            _add(j.center, ua, j.r_stop), _right((-ua[0], -ua[1])), (ka + 0.5) * w
                        )
                        B = _add(_add(j.center, ub, j.r_stop), _right(ub), (kb + 0.5) * w)
                        if movement == "straight":
                            lane = StraightLane(
                                A,
                                B,
                                width=w,
                                line_types=(LineType.NONE, LineType.NONE),
                                speed_limit=self.spec.speed_limit,
                            )
                        else:
                            lane = TurnLane(
                                A, h_in, B, h_out, width=w, speed_limit=self.spec.speed_limit
                            )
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
                        src, dst = arm_a.in_lanes[ka], arm_b.out_lanes[kb]
                        self.info[src].successors.append(uid)
                        self.info[uid].predecessors.append(src)
                        self.info[uid].successors.append(dst)
                        self.info[dst].predecessors.append(uid)

    # -------------------------------------------------------------- junction furniture
    def make_furniture(self) -> None:
        """Stop lines, crosswalks, stop signs and signal heads."""
        s = self.spec
        w = s.lane_width
        self.crosswalks: list[Crosswalk] = []
        for j in self.junctions:
            for name, arm in j.arms.items():
                u = ARM_DIRECTIONS[name]
                inward = (-u[0], -u[1])
                r_in = _right(inward)  # side of the incoming lanes
                p_stop = _add(j.center, u, j.r_stop)
                arm.stop_line = np.array([p_stop, _add(p_stop, r_in, arm.n_lanes * w)])
                # Crosswalk across the whole carriageway (parking strips included).
                c0 = _add(j.center, u, j.r_crosswalk)
                c1 = _add(j.center, u, j.r_crosswalk + CROSSWALK_WIDTH)
                lat = _left(u)
                poly = np.array(
                    [
                        _add(c0, lat, -arm.curb),
                        _add(c1, lat, -arm.curb),
                        _add(c1, lat, arm.curb),
                        _add(c0, lat, arm.curb),
                    ]
                )
                mid = _add(j.center, u, j.r_crosswalk + CROSSWALK_WIDTH / 2)
                side = arm.curb + s.sidewalk_width / 2
                ends = np.array([_add(mid, lat, -side), _add(mid, lat, side)])  # R side, L side
                cw = Crosswalk(
                    id=len(self.crosswalks),
                    junction=j.id,
                    arm=name,
                    polygon=poly,
                    ends=ends,
                    length=float(2 * side),
                )
                self.crosswalks.append(cw)
                arm.crosswalk = cw.id
                stop_here = j.control == "all_way_stop" or (
                    j.control == "two_way_stop" and not arm.major
                )
                if stop_here:
                    post = _add(_add(j.center, u, j.r_stop + 0.8), r_in, arm.curb + 0.8)
                    arm.stop_sign = (float(post[0]), float(post[1]))
                if j.control == "signal":
                    # Far-side mast arm (US style): the head hangs over the approach lanes beyond the
                    # junction, visible from the stop line.
                    far = _add(j.center, u, -(j.r_crosswalk + CROSSWALK_WIDTH + 1.0))
                    head = _add(far, r_in, arm.n_lanes * w / 2)
                    opp = j.arms.get(OPPOSITE[name])
                    pole_off = (opp.curb if opp else max(j.half_x, j.half_y)) + 0.8
                    pole = _add(far, r_in, pole_off)
                    arm.signal_head = (float(head[0]), float(head[1]), 5.2)
                    arm.signal_pole = (float(pole[0]), float(pole[1]))

    def make_conflicts(self, table: LaneTable) -> None:
        for j in self.junctions:
            polys = {c: table.polyline(c) for c in j.connectors}
            svals = {c: np.linspace(0.0, table.length[c], len(polys[c])) for c in j.connectors}
            for c in j.connectors:
                j.conflicts[c] = []
            cons = j.connectors
            for ia, ca in enumerate(cons):
                for cb in cons[ia + 1 :]:
                    A, B = polys[ca], polys[cb]
                    d = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
                    close = d < CONFLICT_DISTANCE
                    if not close.any():
                        continue
                    ia_idx = np.flatnonzero(close.any(axis=1))
                    ib_idx = np.flatnonzero(close.any(axis=0))
                    same_src = self.info[ca].predecessors == self.info[cb].predecessors
                    same_dst = self.info[ca].successors == self.info[cb].successors
                    kind = "diverge" if same_src else "merge" if same_dst else "cross"
                    sa0, sa1 = float(svals[ca][ia_idx[0]]), float(svals[ca][ia_idx[-1]])
                    sb0, sb1 = float(svals[cb][ib_idx[0]]), float(svals[cb][ib_idx[-1]])
                    j.conflicts[ca].append(Conflict(cb, sa0, sa1, sb0, sb1, kind))
                    j.conflicts[cb].append(Conflict(ca, sb0, sb1, sa0, sa1, kind))
            for c in cons:
                j.crossings[c] = []
                P = polys[c]
                for _name, arm in j.arms.items():
                    cw = self.crosswalks[arm.crosswalk]
                    inside = _points_in_quad(P, cw.polygon, margin=1.0)
                    if inside.any():
                        idx = np.flatnonzero(inside)
                        j.crossings[c].append(
                            (cw.id, float(svals[c][idx[0]]), float(svals[c][idx[-1]]))
                        )

    # ------------------------------------------------------------- pedestrian network
    def make_ped_network(self) -> None:
        s = self.spec
        nodes: list[tuple[float, float]] = []
        node_id: dict[tuple[int, str, str], int] = {}
        edges: list[PedEdge] = []
        for j in self.junctions:
            for name, arm in j.arms.items():
                cw = self.crosswalks[arm.crosswalk]
                for side, p in zip(("R", "L"), cw.ends, strict=True):
                    node_id[(j.id, name, side)] = len(nodes)
                    nodes.append((float(p[0]), float(p[1])))
                a, b = node_id[(j.id, name, "R")], node_id[(j.id, name, "L")]
                edges.append(
                    PedEdge(len(edges), a, b, np.array([nodes[a], nodes[b]]), "crosswalk", cw.id)
                )
            # Around each corner, or straight past a missing arm.
            for name in ARM_DIRECTIONS:
                if name not in j.arms:
                    continue
                nxt = CCW_NEXT[name]
                if nxt in j.arms:
                    pts = self._corner_path(j, name, nxt)
                    a, b = node_id[(j.id, name, "L")], node_id[(j.id, nxt, "R")]
                else:
                    opp = OPPOSITE[name]
                    if opp not in j.arms or CCW_NEXT[nxt] != opp:
                        continue
                    a, b = node_id[(j.id, name, "L")], node_id[(j.id, opp, "R")]
                    pts = np.array([nodes[a], nodes[b]])
                edges.append(PedEdge(len(edges), a, b, pts, "sidewalk"))
        for road in self.roads:
            (ja, aa), (jb, ab) = road.ends
            JA, JB = self.junctions[ja], self.junctions[jb]
            ext0 = _add(JA.center, ARM_DIRECTIONS[aa], JA.r_crosswalk + CROSSWALK_WIDTH / 2)
            ext1 = _add(JB.center, ARM_DIRECTIONS[ab], JB.r_crosswalk + CROSSWALK_WIDTH / 2)
            line = np.concatenate([[ext0], road.centerline, [ext1]])
            side = road.curb + s.sidewalk_width / 2
            for sign, sa, sb in ((1.0, "L", "R"), (-1.0, "R", "L")):
                pts = _offset_polyline(line, sign * side)
                a, b = node_id[(ja, aa, sa)], node_id[(jb, ab, sb)]
                pts[0], pts[-1] = nodes[a], nodes[b]
                edges.append(PedEdge(len(edges), a, b, pts, "sidewalk"))
        self.ped_nodes = np.asarray(nodes, dtype=np.float64)
        self.ped_edges = edges
        self.ped_adjacency = [[] for _ in nodes]
        for e in edges:
            self.ped_adjacency[e.a].append(e.id)
            self.ped_adjacency[e.b].append(e.id)

    def _corner_path(self, j: Junction, d1: str, d2: str) -> np.ndarray:
        """Sidewalk centre line around the corner between arms d1 and d2 (d2 = d1 rotated +90°)."""
        s = self.spec
        a1, a2 = j.arms[d1], j.arms[d2]
        u1, u2 = ARM_DIRECTIONS[d1], ARM_DIRECTIONS[d2]
        rho = max(self._fillet_radius(j, d1, d2), s.sidewalk_width / 2 + 0.5)
        # Fillet centre: tangent to arm d1's curb line and arm d2's curb line. The sidewalk lies
        # inside the fillet circle (the block side), the carriageway outside it.
        f = _add(_add(j.center, u1, a2.curb + rho), u2, a1.curb + rho)
        r = rho - s.sidewalk_width / 2
        start = self.crosswalks[a1.crosswalk].ends[1]
        end = self.crosswalks[a2.crosswalk].ends[0]
        base = math.atan2(-u2[1], -u2[0])  # tangent point on arm d1's curb
        ang = base - np.linspace(
            0.0, math.pi / 2, 10
        )  # sweeps to the tangent point on arm d2's curb
        arc = np.stack([f[0] + r * np.cos(ang), f[1] + r * np.sin(ang)], axis=1)
        return np.concatenate([[start], arc, [end]])

    def _fillet_radius(self, j: Junction, d1: str, d2: str) -> float:
        """Largest curb fillet (<= 8 m) that keeps the hugging right-turn lane on the carriageway."""
        a1, a2 = j.arms[d1], j.arms[d2]
        u1, u2 = ARM_DIRECTIONS[d1], ARM_DIRECTIONS[d2]
        # The right turn from arm d1 into arm d2 hugs this corner.
        turn = [
            c for c in j.connectors if self.info[c].from_arm == d1 and self.info[c].to_arm == d2
        ]
        pts = np.concatenate([self.table_tmp.polyline(c) for c in turn]) if turn else None
        best = 1.0
        for rho in np.arange(8.0, 0.99, -0.25):
            f = _add(_add(j.center, u1, a2.curb + rho), u2, a1.curb + rho)
            if (
                pts is None
                or np.min(np.linalg.norm(pts - np.asarray(f), axis=1))
                >= rho + self.spec.lane_width / 2 - 0.05
            ):
                best = float(rho)
                break
        return best

    # ------------------------------------------------------------------------ props
    def make_props(self) -> None:
        s, rng = self.spec, self.rng
        w = s.lane_width
        buildings = []
        sw = s.sidewalk_width
        for i in range(s.columns - 1):
            for j in range(s.rows - 1):
                x0 = (
                    self.xs[i]
                    + self.n_v[i] * w
                    + (s.parking_width if self.park_v[i] else 0)
                    + sw
                    + 3.0
                )
                x1 = (
                    self.xs[i + 1]
                    - self.n_v[i + 1] * w
                    - (s.parking_width if self.park_v[i + 1] else 0)
                    - sw
                    - 3.0
                )
                y0 = (
                    self.ys[j]
                    + self.n_h[j] * w
                    + (s.parking_width if self.park_h[j] else 0)
                    + sw
                    + 3.0
                )
                y1 = (
                    self.ys[j + 1]
                    - self.n_h[j + 1] * w
                    - (s.parking_width if self.park_h[j + 1] else 0)
                    - sw
                    - 3.0
                )
                nx, ny = int(rng.integers(1, 4)), int(rng.integers(1, 4))
                xe = np.linspace(x0, x1, nx + 1)
                ye = np.linspace(y0, y1, ny + 1)
                for a in range(nx):
                    for b in range(ny):
                        gap = rng.uniform(2.0, 6.0)
                        bx0, bx1 = xe[a] + gap / 2, xe[a + 1] - gap / 2
                        by0, by1 = ye[b] + gap / 2, ye[b + 1] - gap / 2
                        if bx1 - bx0 < 6 or by1 - by0 < 6:
                            continue
                        cx, cy = (bx0 + bx1) / 2, (by0 + by1) / 2
                        if self._near_ring_corner(bx0, by0, bx1, by1):
                            continue
                        h = rng.uniform(s.building_height_min, s.building_height_max)
                        buildings.append((cx, cy, (bx1 - bx0) / 2, (by1 - by0) / 2, 0.0, h))
        self.buildings = np.asarray(buildings, dtype=np.float64).reshape(-1, 6)
        poles = []
        for j in self.junctions:
            for arm in j.arms.values():
                if arm.signal_pole is not None:
                    poles.append((*arm.signal_pole, 0.2, 6.0))
                if arm.stop_sign is not None:
                    poles.append((*arm.stop_sign, 0.06, 2.4))
        if s.lamp_spacing > 0:
            for road in self.roads:
                for sign in (1.0, -1.0):
                    line = _offset_polyline(road.centerline, sign * (road.curb + sw - 0.4))
                    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
                    cum = np.concatenate([[0.0], np.cumsum(seg)])
                    for d in np.arange(12.0, cum[-1] - 12.0, s.lamp_spacing):
                        p = np.array([np.interp(d, cum, line[:, 0]), np.interp(d, cum, line[:, 1])])
                        poles.append((p[0], p[1], 0.15, 7.0))
        self.poles = np.asarray(poles, dtype=np.float64).reshape(-1, 4)
        parked = []
        for road in self.roads:
            if not road.parking:
                continue
            for direction in (0, 1):
                line = road.centerline if direction == 0 else road.centerline[::-1]
                lat = -(road.n_lanes * w + s.parking_width / 2)  # right of travel
                pts = _offset_polyline(line, lat)
                seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
                cum = np.concatenate([[0.0], np.cumsum(seg)])
                d = 10.0 + rng.exponential(1.0 / max(s.parked_car_density, 1e-6))
                while d < cum[-1] - 10.0:
                    k = int(np.searchsorted(cum, d)) - 1
                    p = pts[k] + (pts[k + 1] - pts[k]) * ((d - cum[k]) / max(seg[k], 1e-9))
                    yaw = math.atan2(pts[k + 1][1] - pts[k][1], pts[k + 1][0] - pts[k][0])
                    parked.append((p[0], p[1], 2.25, 0.95, yaw))
                    d += 6.5 + rng.exponential(1.0 / max(s.parked_car_density, 1e-6))
        self.parked = np.asarray(parked, dtype=np.float64).reshape(-1, 5)

    def _near_ring_corner(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        s = self.spec
        keep_out = s.corner_radius + 2 * s.lane_width * s.ring_lanes + s.sidewalk_width + 4.0
        for n in self.corners:
            cx, cy = self.node_pos(n)
            dx = max(x0 - cx, 0.0, cx - x1)
            dy = max(y0 - cy, 0.0, cy - y1)
            if math.hypot(dx, dy) < keep_out:
                return True
        return False

    @staticmethod
    def _junction_rect(
        j: Junction, u1, u2, lo1: float, hi1: float, lo2: float, hi2: float
    ) -> np.ndarray:
        """Rectangle spanning [lo1, hi1] along ``u1`` and [lo2, hi2] along ``u2`` from a junction centre."""
        return np.asarray(
            [
                _add(_add(j.center, u1, lo1), u2, lo2),
                _add(_add(j.center, u1, hi1), u2, lo2),
                _add(_add(j.center, u1, hi1), u2, hi2),
                _add(_add(j.center, u1, lo1), u2, hi2),
            ]
        )

    def surfaces(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Sidewalk and parking-strip polygons for rendering."""
        s = self.spec
        sidewalks, strips = [], []
        for road in self.roads:
            (ja, aa), (jb, ab) = road.ends
            JA, JB = self.junctions[ja], self.junctions[jb]
            ext0 = _add(JA.center, ARM_DIRECTIONS[aa], JA.r_crosswalk)
            ext1 = _add(JB.center, ARM_DIRECTIONS[ab], JB.r_crosswalk)
            line = np.concatenate([[ext0], road.centerline, [ext1]])
            for sign in (1.0, -1.0):
                side = _offset_polyline(line, sign * (road.curb + s.sidewalk_width / 2))
                sidewalks.append(_band_polygon(side, s.sidewalk_width / 2, s.sidewalk_width / 2))
                if road.parking:
                    mid = _offset_polyline(line, sign * (road.curb - s.parking_width / 2))
                    strips.append(_band_polygon(mid, s.parking_width / 2, s.parking_width / 2))
        sw = s.sidewalk_width
        for j in self.junctions:
            # Corner L-shapes joining the streets' sidewalks (the carriageway drawn on top cuts the
            # curb fillets out of them); a straight strip past a T-junction's missing arm.
            for name in ARM_DIRECTIONS:
                nxt = CCW_NEXT[name]
                a1, a2 = j.arms.get(name), j.arms.get(nxt)
                u1, u2 = ARM_DIRECTIONS[name], ARM_DIRECTIONS[nxt]
                if a1 is not None and a2 is not None:
                    for lo1, hi1, lo2, hi2 in (
                        (a2.curb, j.r_crosswalk, a1.curb, a1.curb + sw),
                        (a2.curb, a2.curb + sw, a1.curb, j.r_crosswalk),
                    ):
                        sidewalks.append(self._junction_rect(j, u1, u2, lo1, hi1, lo2, hi2))
                elif a1 is None and a2 is not None and OPPOSITE[nxt] in j.arms:
                    # Arm ``name`` is missing: the through street (along ``nxt``) keeps its sidewalk.
                    sidewalks.append(
                        self._junction_rect(
                            j, u2, u1, -j.r_crosswalk, j.r_crosswalk, a2.curb, a2.curb + sw
                        )
                    )
        return sidewalks, strips


def _points_in_quad(points: np.ndarray, quad: np.ndarray, margin: float = 0.0) -> np.ndarray:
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


def build_town(spec: TownSpec) -> Town:
    """Build a town deterministically from its spec.

    Args:
        spec: Town parameters (the same spec always gives the same town).

    Returns:
        The built :class:`Town`.
    """
    b = _Builder(spec)
    b.layout()
    b.make_junctions()
    b.make_roads()
    b.make_connectors()
    table = LaneTable(b.lanes)
    b.table_tmp = table
    b.make_furniture()
    b.make_conflicts(table)
    b.make_ped_network()
    b.make_props()
    sidewalks, strips = b.surfaces()
    margin = 40.0
    allx = np.concatenate([table.gx, b.ped_nodes[:, 0]])
    ally = np.concatenate([table.gy, b.ped_nodes[:, 1]])
    bounds = (
        float(allx.min() - margin),
        float(ally.min() - margin),
        float(allx.max() + margin),
        float(ally.max() + margin),
    )
    return Town(
        spec=spec,
        network=b.network,
        lanes=b.lanes,
        lane_info=b.info,
        table=table,
        junctions=b.junctions,
        roads=b.roads,
        crosswalks=b.crosswalks,
        ped_nodes=b.ped_nodes,
        ped_edges=b.ped_edges,
        ped_adjacency=b.ped_adjacency,
        sidewalks=sidewalks,
        parking_strips=strips,
        buildings=b.buildings,
        poles=b.poles,
        parked_cars=b.parked,
        bounds=bounds,
    )
