"""Town parameters: :class:`TownSpec`, the seed and sizes a procedural town is built from.

A spec fully determines its town (:func:`~pcsg_bench.envs.road.town.build_town`); specs travel in
suite files as JSON (:meth:`TownSpec.to_dict` / :meth:`TownSpec.from_dict`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from pcsg_bench.core.bounds import MAX_TOWN_GRID, check_at_most

__all__ = ["CONTROL_KINDS", "TownSpec"]

#: Junction controls, in the order of :attr:`TownSpec.control_weights`.
CONTROL_KINDS = ("signal", "all_way_stop", "two_way_stop", "priority", "priority_right")
# [m] straight road the shortest block keeps between the ring's two corner curves.
MIN_STRAIGHT_BETWEEN_CORNERS = 40.0
MAX_RING_LANES = 2  # most lanes per direction on the ring road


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
        check_at_most("TownSpec.columns", self.columns, MAX_TOWN_GRID)
        check_at_most("TownSpec.rows", self.rows, MAX_TOWN_GRID)
        if not 0 < self.block_min <= self.block_max:
            raise ValueError("TownSpec needs 0 < block_min <= block_max")
        if self.block_min < 2 * self.corner_radius + MIN_STRAIGHT_BETWEEN_CORNERS:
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
        if self.corner_radius <= 2 * MAX_RING_LANES * self.lane_width + self.sidewalk_width:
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
