"""Generated towns and suites: held-out test sets an agent never saw.

* :func:`random_town_spec`: a town whose parameters (grid, blocks, lanes, junction controls,
  parking, buildings, lamps, signal timings) are drawn from a seed, within the named towns'
  variety; every control type occurs.
* :func:`search_route`: how routes are picked among seeded random routes.
  ``scripts/generate_town05_suites.py`` made the fixed ``town05-long-like`` and
  ``town05-short-like`` routes with it.
* :func:`generate_suite`: ``routes`` routes of a length range in a generated town, spread over
  it, with LB1.0's scenarios and background like ``town05-long-like``
  (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`); save it with
  :func:`~pcsg_bench.envs.suites.files.save_suite` and evaluate on the file.

Everything is deterministic: the same arguments give the same town, routes and file bytes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from dataclasses import replace

import numpy as np

from pcsg_bench.core.bounds import MAX_SUITE_ROUTES, check_at_most
from pcsg_bench.envs.road.routes import Route, RouteSpec, build_route
from pcsg_bench.envs.road.town import CONTROL_KINDS, Town, TownSpec
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios.placement import lb1_scenarios
from pcsg_bench.envs.suites.files import GeneratedSuite
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND, RouteSuite

__all__ = [
    "generate_suite",
    "random_town_spec",
    "search_route",
    "variety_score",
]

# Generated towns stay about the size of the named ones (town05-like spans ~1 km).
MAX_TOWN_EXTENT = 1200.0  # [m] along the longer side of the grid
SEARCH_SEEDS = 300  # random routes tried per generated route (~1.3 ms each)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


# ----------------------------------------------------------------------------- towns
def random_town_spec(seed: int, name: str | None = None) -> TownSpec:
    """A town whose parameters are drawn from ``seed`` (always valid, always buildable).

    The ranges span the named towns: 4–7 × 3–6 grids about 0.3–1.2 km across, blocks of
    90–260 m, single-lane to mostly two-lane streets, one or two ring lanes, up to 35 % of the
    interior streets removed (T-junctions), every control type (``require_all_controls``) with
    drawn weights, parking, building heights, lamp spacing and signal timings.

    Args:
        seed: Non-negative seed; it is also the town generator's seed.
        name: Town name (default ``gen-<seed>``).

    Raises:
        ValueError: A negative or non-integer seed, or a bad name.
    """
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"town seed must be a non-negative integer, got {seed!r}")
    name = f"gen-{seed}" if name is None else _check_name(name, "town name")
    # Its own stream: the builder draws from default_rng(seed), and the parameters should not
    # be correlated with the layout drawn from them.
    rng = np.random.default_rng((seed, 0x7053))
    columns = int(rng.integers(4, 8))
    rows = int(rng.integers(3, 7))
    block_room = MAX_TOWN_EXTENT / (max(columns, rows) - 1)  # longest block that keeps the extent
    block_min = float(round(rng.uniform(90.0, min(180.0, block_room - 40.0))))
    block_max = block_min + float(round(rng.uniform(20.0, min(80.0, block_room - block_min))))
    two_lane = float(round(rng.uniform(0.2, 0.8), 2))
    if rng.random() < 0.3:
        two_lane = 0.0  # a town of single-lane streets (town01/02/07-like)
    ring_lanes = 2 if two_lane > 0 and rng.random() < 0.7 else 1
    raw = rng.uniform(0.05, 1.0, len(CONTROL_KINDS))
    weights = tuple(float(round(w, 2)) for w in raw / raw.sum())
    height_min = float(round(rng.uniform(4.0, 12.0), 1))
    green_min = float(round(rng.uniform(15.0, 25.0), 1))
    return TownSpec(
        name=name,
        seed=seed,
        columns=columns,
        rows=rows,
        block_min=block_min,
        block_max=block_max,
        two_lane_fraction=two_lane,
        ring_lanes=ring_lanes,
        removed_fraction=float(round(rng.uniform(0.0, 0.35), 2)),
        control_weights=weights,
        require_all_controls=True,
        parking_fraction=float(round(rng.uniform(0.0, 0.6), 2)),
        parked_car_density=float(round(rng.uniform(0.02, 0.06), 3)),
        building_height_min=height_min,
        building_height_max=float(round(height_min + rng.uniform(6.0, 48.0), 1)),
        lamp_spacing=float(round(rng.uniform(25.0, 60.0))),
        green_min=green_min,
        green_max=float(round(green_min + rng.uniform(0.0, 12.0), 1)),
        yellow=float(round(rng.uniform(3.0, 4.0), 1)),
        all_red=float(round(rng.uniform(1.0, 3.0), 1)),
    )


def _check_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name.endswith(".json"):
        raise ValueError(
            f"{what} must be letters, digits, '.', '_' or '-' (not ending in .json), got {name!r}"
        )
    return name


# ---------------------------------------------------------------------------- routes
def variety_score(town: Town, route: Route, min_controls: int) -> tuple[bool, int, int]:
    """How varied a route is: (at least ``min_controls`` control kinds, kinds, junctions)."""
    controls = {town.junctions[j].control for j, _a, _c in route.junctions}
    return (len(controls) >= min_controls, len(controls), len(route.junctions))


def search_route(
    town: Town,
    seeds: Iterable[int],
    min_length: float,
    max_length: float,
    min_controls: int = 1,
    score: Callable[[Route], tuple] | None = None,
    route_id: str = "search",
) -> Route | None:
    """The best seeded random route of ``min_length``–``max_length`` metres.

    Each seed draws a route (:func:`~pcsg_bench.envs.road.routes.random_route_spec`); those that
    cannot be drawn or whose length falls outside the range are skipped. The best is the one
    with the highest ``score`` (the first of equals, in seed order).

    Args:
        town: The town.
        seeds: Random route seeds to try, in order.
        min_length: Shortest length [m].
        max_length: Longest length [m].
        min_controls: For the default score (:func:`variety_score`).
        score: Key to maximise (default :func:`variety_score` with ``min_controls``).
        route_id: Id of the routes built.

    Returns:
        The best route (its ``spec`` explicit: start, turns, end), or ``None`` when no seed
        gave a route in the range.
    """
    best: tuple[tuple, Route] | None = None
    for seed in seeds:
        try:
            r = build_route(
                town,
                RouteSpec(
                    route_id,
                    town.name,
                    seed=int(seed),
                    min_length=min_length,
                    max_length=max_length,
                ),
            )
        except ValueError:
            continue
        if not min_length <= r.length <= max_length:
            continue
        key = score(r) if score is not None else variety_score(town, r, min_controls)
        if best is None or key > best[0]:
            best = (key, r)
    return None if best is None else best[1]


# ---------------------------------------------------------------------------- suites
def generate_suite(
    town_seed: int,
    routes: int,
    length: tuple[float, float],
    name: str | None = None,
    seed: int | None = None,
) -> GeneratedSuite:
    """``routes`` routes of ``length`` metres in the town of :func:`random_town_spec`.

    Route ``n`` aims at the ``n``-th of ``routes`` equal slices of the length range (widened to
    at least 10 % of its length), else anywhere in the range. Among :data:`SEARCH_SEEDS` random
    routes it prefers, in order: several junction control kinds (three, or all the town has),
    a start road no earlier route started on, junctions no earlier route passed (the routes
    spread over the town), more control kinds, more junctions. LB1.0's scenarios are placed as
    on ``town05-long-like`` (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`), and
    the suite runs in LB1.0's background.

    Args:
        town_seed: Seed of the town (:func:`random_town_spec`, named ``gen-<town_seed>``).
        routes: Number of routes (>= 1).
        length: ``(shortest, longest)`` route length [m].
        name: Suite name (default ``gen-<town_seed>-<routes>x<A>-<B>m``, plus ``-s<seed>``);
            route ids are ``<name>/00``, ``<name>/01``, ...
        seed: Seed of the route search (default ``town_seed``).

    Returns:
        The town's spec and the suite (save it with
        :func:`~pcsg_bench.envs.suites.files.save_suite`).

    Raises:
        ValueError: Bad arguments, or no route of that length in the town.
    """
    lo, hi, seed = _check_arguments(routes, length, town_seed if seed is None else seed)
    spec = random_town_spec(town_seed)
    if name is None:
        name = f"gen-{town_seed}-{routes}x{lo:g}-{hi:g}m" + (
            f"-s{seed}" if seed != town_seed else ""
        )
    name = _check_name(name, "suite name")
    town = get_town(spec)
    _probe_length_range(town, spec.name, lo, hi, seed)
    picker = _RoutePicker(town, spec.name, lo, hi, seed)
    width = max(2, len(str(routes - 1)))
    specs = [picker.pick(n, routes, f"{name}/{n:0{width}d}") for n in range(routes)]
    description = (
        f"{routes} generated routes ({lo:g}-{hi:g} m) with LB1.0 scenarios in {spec.name} "
        f"(town seed {town_seed}, route seed {seed})"
    )
    return GeneratedSuite(
        spec, RouteSuite(name, description, tuple(specs), background=LB1_BACKGROUND)
    )


def _check_arguments(
    routes: int, length: tuple[float, float], seed: int
) -> tuple[float, float, int]:
    """``(shortest, longest, seed)`` after checking :func:`generate_suite`'s arguments."""
    if not isinstance(routes, int) or isinstance(routes, bool) or routes < 1:
        raise ValueError(f"routes must be a positive integer, got {routes!r}")
    check_at_most("routes", routes, MAX_SUITE_ROUTES)
    try:
        lo, hi = (float(v) for v in length)
    except (TypeError, ValueError):
        raise ValueError(f"length must be (shortest, longest) in metres, got {length!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"length must be 0 < shortest < longest metres, got {lo:g}-{hi:g}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return lo, hi, seed


def _probe_length_range(town: Town, town_name: str, lo: float, hi: float, seed: int) -> None:
    """Fail early when the town cannot hold a route of ``lo``–``hi`` m.

    A range the town cannot hold fails every seed, each after many drawing attempts (seconds
    for very long ranges): a few seeds over the whole range tell it early.
    """
    probe = [int(s) for s in np.random.default_rng((seed, 0x9B0E)).integers(0, 2**31, 40)]
    if search_route(town, probe, lo, hi) is None:
        raise ValueError(
            f"no route of {lo:g}-{hi:g} m in town {town_name} ({len(town.junctions)} "
            "junctions; a route passes 1 to 60 of them); try another length range"
        )


class _RoutePicker:
    """Picks the routes of a generated suite one by one, spreading them over the town."""

    def __init__(self, town: Town, town_name: str, lo: float, hi: float, seed: int) -> None:
        self.town, self.town_name, self.lo, self.hi = town, town_name, lo, hi
        self.min_controls = min(3, len({j.control for j in town.junctions}))
        self.rng = np.random.default_rng((seed, 0x5E4C))
        self.visited: set[int] = set()
        self.start_roads: set[int] = set()

    def score(self, r: Route) -> tuple:
        """Preference of a candidate route (larger is better; see :func:`generate_suite`)."""
        enough, n_kinds, n_junctions = variety_score(self.town, r, self.min_controls)
        new_junctions = len({j for j, _a, _c in r.junctions} - self.visited)
        return (
            enough,
            r.spec.start[0] not in self.start_roads,
            new_junctions,
            n_kinds,
            n_junctions,
        )

    def pick(self, n: int, routes: int, route_id: str) -> RouteSpec:
        """The spec of route ``n`` of ``routes`` (aimed at the ``n``-th length slice)."""
        lo, hi = self.lo, self.hi
        slot_lo = lo + (hi - lo) * n / routes
        slot_hi = lo + (hi - lo) * (n + 1) / routes
        grow = max(0.0, 0.1 * 0.5 * (slot_lo + slot_hi) - (slot_hi - slot_lo)) / 2
        window = (max(lo, slot_lo - grow), min(hi, slot_hi + grow))
        seeds = [int(s) for s in self.rng.integers(0, 2**31, size=SEARCH_SEEDS)]
        route = search_route(self.town, seeds, *window, score=self.score, route_id=route_id)
        if route is None and window != (lo, hi):
            route = search_route(self.town, seeds, lo, hi, score=self.score, route_id=route_id)
        if route is None:
            raise ValueError(
                f"no route of {lo:g}-{hi:g} m in town {self.town_name} "
                f"({len(self.town.junctions)} junctions) among {SEARCH_SEEDS} random routes; "
                "try another length range"
            )
        route = _rounded(self.town, route, lo, hi)
        self.visited |= {j for j, _a, _c in route.junctions}
        if self.visited >= set(range(len(self.town.junctions))):
            self.visited.clear()  # every junction covered: spread the next routes afresh
        self.start_roads.add(route.spec.start[0])
        return replace(route.spec, scenarios=tuple(lb1_scenarios(self.town, route)))


def _rounded(town: Town, route: Route, lo: float, hi: float) -> Route:
    """The route with its start and end rounded to 0.1 m (readable files), if still in range."""
    road, direction, lane, s = route.spec.start
    end = route.spec.end_s
    # Nearest first; a route at the end of the range may need its end rounded the other way.
    for end_s in (round(end, 1), math.floor(end * 10) / 10, math.ceil(end * 10) / 10):
        spec = replace(route.spec, start=(road, direction, lane, round(s, 1)), end_s=end_s)
        try:
            rounded = build_route(town, spec)
        except ValueError:
            continue
        if lo <= rounded.length <= hi:
            return rounded
    return route
