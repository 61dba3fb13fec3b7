"""The town model: what a built town is made of (lanes' roles, roads, junctions, crosswalks,
the pedestrian network and the static props), and the compass of junction arms.

Everything here is plain data produced by :func:`~pcsg_bench.envs.road.town.build_town`; the
builder modules (:mod:`pcsg_bench.envs.road.town_builder`) fill it in.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import RoadNetwork

from pcsg_bench.envs.road.lanes import LaneTable
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = [
    "ARM_DIRECTIONS",
    "CCW_NEXT",
    "CORNER_MARGIN",
    "CROSSWALK_WIDTH",
    "OPPOSITE",
    "STOP_LINE_GAP",
    "Arm",
    "Buildings",
    "Conflict",
    "Crosswalk",
    "Footprints",
    "Junction",
    "LaneInfo",
    "ParkedCars",
    "PedEdge",
    "Poles",
    "PropTable",
    "Road",
    "Town",
]

#: Unit vector of each junction arm, from the junction centre outwards.
ARM_DIRECTIONS: dict[str, tuple[float, float]] = {
    "E": (1.0, 0.0),
    "N": (0.0, 1.0),
    "W": (-1.0, 0.0),
    "S": (0.0, -1.0),
}
OPPOSITE = {"E": "W", "W": "E", "N": "S", "S": "N"}
CCW_NEXT = {"E": "N", "N": "W", "W": "S", "S": "E"}  # the arm 90° counter-clockwise

CROSSWALK_WIDTH = 3.0  # [m] along the arm
CORNER_MARGIN = 2.0  # [m] between the crossing carriageway and the crosswalk
STOP_LINE_GAP = 1.0  # [m] between the crosswalk and the stop line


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


_Table = TypeVar("_Table", bound="PropTable")


def _column(index: int, doc: str) -> property:
    """A read-only property giving column ``index`` of a prop table's rows (a view, no copy)."""
    return property(lambda self: self.rows[:, index], doc=doc)


@dataclass(frozen=True, eq=False)
class PropTable:
    """Props of one kind: one row per prop in a float array, columns named by ``COLUMNS``.

    The named columns are views of :attr:`rows` (vectorised consumers read them without a copy).
    Iterating gives the rows and ``np.asarray`` the ``(n, len(COLUMNS))`` array, so code written
    for the untyped array form (unpacking rows) keeps working.

    Attributes:
        rows: ``(n, len(COLUMNS))`` float64 rows [m, rad].
    """

    COLUMNS: ClassVar[tuple[str, ...]] = ()
    rows: np.ndarray

    @classmethod
    def from_rows(cls: type[_Table], rows: list[tuple[float, ...]]) -> _Table:
        """The table of a list of rows in ``COLUMNS`` order (empty list: no props)."""
        return cls(np.asarray(rows, dtype=np.float64).reshape(-1, len(cls.COLUMNS)))

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter(self.rows)

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        return np.array(self.rows, dtype=dtype, copy=copy)

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, len(COLUMNS))``."""
        return self.rows.shape


@dataclass(frozen=True, eq=False)
class Footprints(PropTable):
    """Props standing on an oriented rectangle (see :class:`PropTable`)."""

    COLUMNS: ClassVar[tuple[str, ...]] = ("cx", "cy", "half_length", "half_width", "yaw")
    cx = _column(0, "Footprint centre x [m].")
    cy = _column(1, "Footprint centre y [m].")
    half_length = _column(2, "Half the footprint length (along ``yaw``) [m].")
    half_width = _column(3, "Half the footprint width [m].")
    yaw = _column(4, "Footprint heading [rad].")

    @property
    def footprints(self) -> np.ndarray:
        """(n, 5) rows ``cx, cy, half_length, half_width, yaw`` (a view) [m, rad]."""
        return self.rows[:, :5]


@dataclass(frozen=True, eq=False)
class Buildings(Footprints):
    """The buildings of a town: box prisms on the ground (see :class:`PropTable`)."""

    COLUMNS: ClassVar[tuple[str, ...]] = (*Footprints.COLUMNS, "height")
    height = _column(5, "Roof height above the ground [m].")


@dataclass(frozen=True, eq=False)
class Poles(PropTable):
    """Street lamps, signal poles and sign posts: vertical cylinders (see :class:`PropTable`)."""

    COLUMNS: ClassVar[tuple[str, ...]] = ("x", "y", "radius", "height")
    x = _column(0, "Foot x [m].")
    y = _column(1, "Foot y [m].")
    radius = _column(2, "Radius [m].")
    height = _column(3, "Top above the ground [m].")


PARKED_CAR_HEIGHT = 1.5
"""Height of a parked car [m] (the props table holds footprints only)."""
BUILDING_ID_BASE = 1_000_000
"""Actor id of building ``k`` is ``BUILDING_ID_BASE + k`` (the ego is 0, moving actors from 2)."""
POLE_ID_BASE = 2_000_000
"""Actor id of pole ``k`` is ``POLE_ID_BASE + k``."""
PARKED_CAR_ID_BASE = 3_000_000
"""Actor id of parked car ``k`` is ``PARKED_CAR_ID_BASE + k``."""


@dataclass(frozen=True, eq=False)
class ParkedCars(Footprints):
    """Cars parked along the parking strips, heading with their side's traffic (see :class:`PropTable`)."""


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
        buildings: Buildings, named columns ``cx, cy, half_length, half_width, yaw, height``
            [m, rad] (iterating gives (6,) rows).
        poles: Lamps, signal poles and sign posts, columns ``x, y, radius, height`` [m].
        parked_cars: Parked cars, columns ``cx, cy, half_length, half_width, yaw`` [m, rad].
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
    buildings: Buildings
    poles: Poles
    parked_cars: ParkedCars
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
