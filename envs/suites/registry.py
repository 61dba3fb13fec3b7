"""The route-suite registry: suites by name, suite files by path, routes built once per process.

Register your own with :func:`register_suite`. The built-in suites (:mod:`.builtin`: ``training``,
``smoke``) and the evaluation suites (:mod:`.town05`: ``town05-long-like``,
``town05-short-like``) are registered when :mod:`pcsg_bench.envs.suites` is imported.
A suite file (:mod:`pcsg_bench.envs.suites.files`) is accepted wherever a suite name is: its path
loads it, registers its town and its suite, and returns it.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from pcsg_bench.envs.road.routes import Route, RouteSpec, build_route
from pcsg_bench.envs.road.towns import get_town, register_town
from pcsg_bench.envs.scenarios.placement import lb1_scenarios
from pcsg_bench.envs.suites.files import load_suite_file
from pcsg_bench.envs.suites.suite import RouteSuite

__all__ = [
    "get_route",
    "get_suite",
    "is_suite_path",
    "list_suites",
    "register_suite",
]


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
    (by resolved path); loading registers its town (:func:`~pcsg_bench.envs.road.towns.register_town`)
    and its suite under the file's suite name, so worker processes that get the path load the
    same suite.

    Raises:
        ValueError: Unknown name (the message lists the registered suites), a bad suite file,
            or a file whose town or suite name is taken by a different one.
        FileNotFoundError: A ``.json`` path that does not exist.
    """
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
    return list(_SUITES.values())


_ROUTES: dict[int, tuple[RouteSpec, Route]] = {}
_WITH_SCENARIOS: dict[int, tuple[RouteSpec, Route]] = {}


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
    """Build (or fetch from the per-process cache) a route of a suite.

    For a suite ``with_scenarios``, a route without scenarios of its own is built, LB1.0's
    scenarios are placed on it (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`),
    and the route with them is returned; a random route keeps the path its seed draws.
    """
    s = get_suite(suite) if isinstance(suite, str) else suite
    spec = s.spec(route)
    if not s.with_scenarios or spec.scenarios:
        return _build(spec)
    hit = _WITH_SCENARIOS.get(id(spec))  # keyed as _build's cache, by the suite's spec object
    if hit is None or hit[0] is not spec:
        if len(_WITH_SCENARIOS) > 512:
            _WITH_SCENARIOS.clear()
        bare = _build(spec)
        town = get_town(spec.town)
        placed = replace(bare.spec, scenarios=tuple(lb1_scenarios(town, bare)))
        hit = (spec, build_route(town, placed))
        _WITH_SCENARIOS[id(spec)] = hit
    return hit[1]
