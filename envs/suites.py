"""Route suites: named, ordered collections of routes, and the registry to add more.

Built in:

* ``training``: 1000 seeded random routes of 200–600 m spread over the seven training towns
  (``town01-like/0000`` ...), for data collection and RL.
* ``smoke``: two short routes in the held-out ``town05-like`` (a left turn at a signalised
  junction after a lane change, a right turn at a stop sign), for tests.

Register your own with :func:`register_suite`; the evaluation suites of the leaderboard
(``town05-long-like``, ``town05-short-like``) are registered by :mod:`pcsg_bench.leaderboard`.
A suite file (:mod:`pcsg_bench.envs.suite_files`) is accepted wherever a suite name is: its path
loads it, registers its town and its suite, and returns it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pcsg_bench.envs.routes import Route, RouteSpec, build_route
from pcsg_bench.envs.towns import TRAINING_TOWNS, get_town

__all__ = [
    "RouteSuite",
    "get_route",
    "get_suite",
    "is_suite_path",
    "list_suites",
    "register_suite",
]


@dataclass(frozen=True)
class RouteSuite:
    """An ordered set of routes.

    Attributes:
        name: Suite name.
        description: One line for ``pcsg-bench routes list``.
        routes: The route specs, in order.
    """

    name: str
    description: str
    routes: tuple[RouteSpec, ...]

    def __post_init__(self) -> None:
        if not self.routes:
            raise ValueError(f"route suite {self.name!r} has no routes")
        ids = [r.route_id for r in self.routes]
        if len(set(ids)) != len(ids):
            raise ValueError(f"route suite {self.name!r} has duplicate route ids")

    def __len__(self) -> int:
        return len(self.routes)

    @property
    def route_ids(self) -> list[str]:
        """Route ids in order."""
        return [r.route_id for r in self.routes]

    @property
    def towns(self) -> list[str]:
        """Towns used, in order of first appearance."""
        return list(dict.fromkeys(r.town for r in self.routes))

    def spec(self, route: int | str) -> RouteSpec:
        """A route spec by index or id.

        Raises:
            ValueError: Unknown id or index out of range (the message lists the valid ones).
        """
        if isinstance(route, (int,)) and not isinstance(route, bool):
            if not 0 <= route < len(self.routes):
                raise ValueError(
                    f"route index {route} out of range for suite {self.name!r} (0..{len(self.routes) - 1})"
                )
            return self.routes[route]
        for r in self.routes:
            if r.route_id == route:
                return r
        shown = self.route_ids[:10]
        more = f" ... ({len(self.routes)} routes)" if len(self.routes) > 10 else ""
        raise ValueError(
            f"unknown route {route!r} in suite {self.name!r}; valid ids: {shown}{more}"
        )


_SUITES: dict[str, RouteSuite] = {}


def register_suite(suite: RouteSuite, overwrite: bool = False) -> None:
    """Add a suite to the registry.

    Raises:
        ValueError: A suite of that name exists and ``overwrite`` is False.
    """
    if suite.name in _SUITES and not overwrite:
        raise ValueError(f"a route suite named {suite.name!r} is already registered")
    _SUITES[suite.name] = suite


def is_suite_path(name: str | os.PathLike[str]) -> bool:
    """Whether ``name`` means a suite file: it ends in ``.json`` or is an existing file."""
    text = os.fspath(name)
    return text.endswith(".json") or os.path.isfile(text)


def get_suite(name: str | os.PathLike[str]) -> RouteSuite:
    """A registered suite by name, or the suite of a suite file by path.

    A registered name wins over a file of the same name. A suite file is read once per process
    (by resolved path); loading registers its town (:func:`~pcsg_bench.envs.towns.register_town`)
    and its suite under the file's suite name, so worker processes that get the path load the
    same suite.

    Raises:
        ValueError: Unknown name (the message lists the registered suites), a bad suite file,
            or a file whose town or suite name is taken by a different one.
        FileNotFoundError: A ``.json`` path that does not exist.
    """
    _ensure_leaderboard_suites()
    key = os.fspath(name)
    hit = _SUITES.get(key)
    if hit is not None:
        return hit
    if is_suite_path(key):
        return _load_suite_file(key)
    raise ValueError(
        f"unknown route suite {key!r}; valid suites: {sorted(_SUITES)} (or a suite file .json)"
    )


_FILE_SUITES: dict[Path, RouteSuite] = {}


def _load_suite_file(path: str) -> RouteSuite:
    resolved = Path(path).resolve()
    hit = _FILE_SUITES.get(resolved)
    if hit is not None:
        return hit
    # Imported here: the file format builds on RouteSuite, defined above.
    from pcsg_bench.envs.suite_files import load_suite_file
    from pcsg_bench.envs.towns import register_town

    generated = load_suite_file(path)
    suite = generated.suite
    try:
        register_town(generated.town)
    except ValueError as exc:
        raise ValueError(f"suite file {path}: {exc}") from None
    current = _SUITES.get(suite.name)
    if current is not None and current != suite:
        raise ValueError(
            f"suite file {path}: a different route suite named {suite.name!r} is already "
            "registered (rename the suite in the file)"
        )
    _SUITES[suite.name] = suite
    _FILE_SUITES[resolved] = suite
    return suite


def list_suites() -> list[RouteSuite]:
    """Every registered suite."""
    _ensure_leaderboard_suites()
    return list(_SUITES.values())


def _ensure_leaderboard_suites() -> None:
    # The evaluation suites live with the leaderboard; importing it registers them.
    try:
        import pcsg_bench.leaderboard.suites  # noqa: F401
    except ModuleNotFoundError as exc:
        if exc.name != "pcsg_bench.leaderboard.suites":
            raise


_ROUTES: dict[int, tuple[RouteSpec, Route]] = {}


def _build(spec: RouteSpec) -> Route:
    # Keyed by the spec object (specs hold scenario dicts, so they are not hashable); the entry
    # keeps the spec alive so its id is never reused.
    hit = _ROUTES.get(id(spec))
    if hit is None or hit[0] is not spec:
        if len(_ROUTES) > 512:
            _ROUTES.clear()
        hit = (spec, build_route(get_town(spec.town), spec))
        _ROUTES[id(spec)] = hit
    return hit[1]


def get_route(suite: str | RouteSuite, route: int | str) -> Route:
    """Build (or fetch from the per-process cache) a route of a suite."""
    s = get_suite(suite) if isinstance(suite, str) else suite
    return _build(s.spec(route))


def _training_suite(n: int = 1000) -> RouteSuite:
    specs = []
    for i in range(n):
        town = TRAINING_TOWNS[i % len(TRAINING_TOWNS)]
        specs.append(
            RouteSpec(
                route_id=f"{town}/{i:04d}",
                town=town,
                seed=10_000 + i,
                min_length=200.0,
                max_length=600.0,
            )
        )
    return RouteSuite(
        "training",
        "1000 seeded random routes (200-600 m) in the seven training towns",
        tuple(specs),
    )


SMOKE_ROUTES = (
    # Lane change to the inner lane, then a left turn at a signalised junction.
    RouteSpec(
        route_id="smoke/signal-left",
        town="town05-like",
        start=(28, 1, 1, 25.0),
        turns="L",
        end_s=110.0,
    ),
    # A right turn at a stop-controlled approach.
    RouteSpec(
        route_id="smoke/stop-right",
        town="town05-like",
        start=(6, 0, 1, 13.0),
        turns="R",
        end_s=110.0,
    ),
)

register_suite(_training_suite())
register_suite(
    RouteSuite(
        "smoke", "two short routes in town05-like (signal, stop sign) for tests", SMOKE_ROUTES
    )
)
