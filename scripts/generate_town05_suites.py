"""Generate the literal route definitions of the town05 evaluation suites.

This documents how ``envs/suites/town05.py``'s routes were produced; the routes themselves are
fixed data (a change here does not change the benchmark until the output is pasted there). The
route search is the library's (:mod:`pcsg_bench.envs.suites.generation`), which also makes user
suites (``pcsg-bench suite generate``). Since benchmark version 3 the routes carry no scenario
list: LB1.0's recipe places their scenarios when they are built
(:func:`pcsg_bench.envs.scenarios.placement.lb1_scenarios`).

Usage: ``python scripts/generate_town05_suites.py > /tmp/suites.txt``
"""

from __future__ import annotations

from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.town import Town
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.suites.generation import search_route

TOWN = "town05-like"
# Town05 Long: 10 routes, 531 ... 2101 m, 12.3 km in all.
LONG_TARGETS = [531, 780, 900, 1010, 1120, 1230, 1350, 1500, 1760, 2101]


def search(town: Town, target: float, tol: float, seeds: range, min_controls: int) -> Route:
    """The most varied route of ``target`` ± ``tol`` × ``target`` metres over ``seeds``."""
    route = search_route(town, seeds, target * (1 - tol), target * (1 + tol), min_controls)
    if route is None:
        raise SystemExit(f"no route of {target} m ± {tol:.0%} over seeds {seeds}")
    return route


def main() -> None:
    town = get_town(TOWN)
    print("LONG = (")
    for n, target in enumerate(LONG_TARGETS):
        r = search(town, target, 0.06, range(1000 + 500 * n, 1500 + 500 * n), 4)
        sp = r.spec
        print(
            f"    _route('town05-long-like/{n:02d}', {sp.start[0]}, {sp.start[1]}, {sp.start[2]}, {sp.start[3]:.1f}, '{sp.turns}', {sp.end_s:.1f}),  # {r.length:.0f} m, {len(r.junctions)} junctions"
        )
    print(")")
    print("SHORT = (")
    for n in range(32):
        target = 100 + (n * 400) / 31
        r = search(town, target, 0.15, range(20000 + 300 * n, 20300 + 300 * n), 2)
        sp = r.spec
        print(
            f"    _route('town05-short-like/{n:02d}', {sp.start[0]}, {sp.start[1]}, {sp.start[2]}, {sp.start[3]:.1f}, '{sp.turns}', {sp.end_s:.1f}),  # {r.length:.0f} m"
        )
    print(")")


if __name__ == "__main__":
    main()
