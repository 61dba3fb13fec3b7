"""Suite files: a route suite and the town it drives in, as one JSON file (no pickle).

A suite file is accepted wherever a suite name is (``get_suite("heldout.json")``,
``gym.make("PCSGUrban-v0", suite="heldout.json")``, ``pcsg-bench evaluate --routes heldout.json``):
it carries the full :class:`~pcsg_bench.envs.road.town.TownSpec`, so a town the agent never saw can be
rebuilt exactly on any machine. Layout (``version`` 2)::

    {
      "format": "pcsg-bench-suite",
      "version": 2,
      "name": "heldout",
      "description": "...",
      "town": {TownSpec.to_dict(): "name", "seed", "columns", ...},
      "background": {"vehicle_density": 6.91, "pedestrian_density": 0.0},
      "routes": [
        {RouteSpec.to_dict(): "route_id", "town", "start", "turns", "end_s", ..., "scenarios"},
        ...
      ]
    }

Every route's ``town`` is the file's town; scenarios are named as in
:mod:`pcsg_bench.envs.scenarios` (``{"name": "Scenario3", "at": ..., "trigger": [x, y]}``).
Version 1 files (benchmark version 2: scenario ``type`` ``S1`` ... ``S10``, no background) are
refused with a note to regenerate them. Files are written atomically, one route per line.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from pcsg_bench.core.atomic import atomic_write
from pcsg_bench.envs.road.routes import RouteSpec, build_route
from pcsg_bench.envs.road.town import TownSpec
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import class_of, validate_scenario
from pcsg_bench.envs.suites.suite import Background, RouteSuite

__all__ = [
    "SUITE_FILE_FORMAT",
    "SUITE_FILE_VERSION",
    "GeneratedSuite",
    "load_suite_file",
    "save_suite",
]

SUITE_FILE_FORMAT = "pcsg-bench-suite"
SUITE_FILE_VERSION = 2
_KEYS = ("format", "version", "name", "description", "town", "background", "routes")


@dataclass(frozen=True)
class GeneratedSuite:
    """A route suite with the town its routes drive in (what a suite file holds).

    Attributes:
        town: The town's spec.
        suite: The routes; every route's ``town`` is ``town.name``.
    """

    town: TownSpec
    suite: RouteSuite

    def __post_init__(self) -> None:
        others = sorted({r.town for r in self.suite.routes} - {self.town.name})
        if others:
            raise ValueError(
                f"suite {self.suite.name!r} has routes in {others}, not in its town "
                f"{self.town.name!r}"
            )

    @property
    def name(self) -> str:
        """The suite's name."""
        return self.suite.name

    def to_dict(self) -> dict:
        """The suite file's JSON document."""
        return {
            "format": SUITE_FILE_FORMAT,
            "version": SUITE_FILE_VERSION,
            "name": self.suite.name,
            "description": self.suite.description,
            "town": self.town.to_dict(),
            "background": self.suite.background.to_dict(),
            "routes": [r.to_dict() for r in self.suite.routes],
        }


def save_suite(path: str | os.PathLike[str], generated: GeneratedSuite) -> Path:
    """Write a suite file atomically (the parent folder is created); returns its path.

    The same suite always gives the same bytes.

    Raises:
        ValueError: A value JSON cannot hold (NaN, inf, a non-JSON type in a scenario).
    """
    text = _dumps(generated.to_dict())
    return atomic_write(path, lambda f: f.write(text), "w")


def _dumps(doc: dict) -> str:
    # One town parameter and one route per line: a suite of dozens of routes stays readable
    # and diffs route by route.
    def one(value: object) -> str:
        return json.dumps(value, allow_nan=False)

    parts = []
    for key, value in doc.items():
        if key == "routes":
            text = "[\n" + ",\n".join(f"    {one(r)}" for r in value) + "\n  ]"
        elif isinstance(value, dict):
            items = ",\n".join(f"    {one(k)}: {one(v)}" for k, v in value.items())
            text = "{\n" + items + "\n  }"
        else:
            text = one(value)
        parts.append(f"  {one(key)}: {text}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


def load_suite_file(path: str | os.PathLike[str], check_routes: bool = False) -> GeneratedSuite:
    """Read and validate a suite file (it registers nothing: ``get_suite(path)`` does).

    Args:
        path: The file.
        check_routes: Also build the town and every route and check each scenario against its
            route (:func:`~pcsg_bench.envs.scenarios.validate_scenario`); otherwise that happens
            when a route is first driven.

    Raises:
        FileNotFoundError: No such file.
        ValueError: One line naming the file and the problem: not JSON, not a suite file, a
            missing or unknown key, an unsupported version, a bad town or route spec.
    """
    where = f"suite file {os.fspath(path)}"
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{where} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{where}: cannot be read ({exc})") from None
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    try:
        generated = _from_doc(doc)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if check_routes:
        _check_routes(generated, where)
    return generated


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a valid number")


def _from_doc(doc: object) -> GeneratedSuite:
    if not isinstance(doc, dict):
        raise ValueError("not a suite file (the top level must be a JSON object)")
    if doc.get("format") != SUITE_FILE_FORMAT:
        raise ValueError(f"not a suite file ('format' must be {SUITE_FILE_FORMAT!r})")
    if doc.get("version") == 1:
        raise ValueError(
            "version 1 suite files hold benchmark-v2 scenarios (types S1 ... S10, no "
            "background); regenerate it with pcsg-bench suite generate"
        )
    missing = [k for k in _KEYS if k not in doc]
    if missing:
        raise ValueError(f"missing key {missing[0]!r}")
    unknown = sorted(set(doc) - set(_KEYS))
    if unknown:
        raise ValueError(f"unknown keys {unknown}")
    version = doc["version"]
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ValueError(f"'version' must be a positive integer, got {version!r}")
    if version > SUITE_FILE_VERSION:
        raise ValueError(
            f"version {version} is newer than this pcsg-bench reads ({SUITE_FILE_VERSION}); "
            "upgrade pcsg-bench"
        )
    name, description = doc["name"], doc["description"]
    if not isinstance(name, str) or not name.strip():
        raise ValueError("'name' must be a non-empty string")
    if not isinstance(description, str):
        raise ValueError("'description' must be a string")
    try:
        town = TownSpec.from_dict(doc["town"])
    except (ValueError, TypeError) as exc:
        raise ValueError(f"bad town: {exc}") from None
    try:
        background = Background.from_dict(doc["background"])
    except (ValueError, TypeError) as exc:
        raise ValueError(f"bad background: {exc}") from None
    routes = doc["routes"]
    if not isinstance(routes, list) or not routes:
        raise ValueError("'routes' must be a non-empty list")
    specs = []
    for k, data in enumerate(routes):
        try:
            spec = RouteSpec.from_dict(data)
            if spec.town != town.name:
                raise ValueError(f"its town {spec.town!r} is not the file's town {town.name!r}")
            for sc in spec.scenarios:
                class_of(sc)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"bad route {k}: {exc}") from None
        specs.append(spec)
    return GeneratedSuite(town, RouteSuite(name, description, tuple(specs), background=background))


def _check_routes(generated: GeneratedSuite, where: str) -> None:
    town = get_town(generated.town)
    for spec in generated.suite.routes:
        try:
            route = build_route(town, spec)
            for sc in spec.scenarios:
                validate_scenario(sc, route, town)
        except ValueError as exc:
            raise ValueError(f"{where}: route {spec.route_id!r}: {exc}") from None
