"""The evaluation suites on the held-out ``town05-like`` (registered when imported).

* ``town05-long-like``: 10 routes of 0.55–2.05 km (12.4 km in all), like CARLA's Town05 Long
  (10 routes, 531–2101 m, 12.3 km), each through junctions of several control types.
* ``town05-short-like``: 32 routes of 100–575 m, like Town05 Short.

Both run as leaderboard 1.0 ran TransFuser's Town05 routes (benchmark version 3): LB1.0's
scenarios (``ControlLoss``, ``DynamicObjectCrossing``, ``VehicleTurningRoute``,
``SignalJunctionCrossingRoute``, ``NoSignalJunctionCrossingRoute``) placed on every route by
LB1.0's recipe (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`), LB1.0's background
(120 vehicles in Town05 as a density, no pedestrians: :data:`~.suite.LB1_BACKGROUND`).

The routes are fixed data: ``(road, direction, lane, s)`` start, the movement at each junction
and the distance into the last road (``scripts/generate_town05_suites.py`` documents how they were
chosen); their scenarios follow from the route and the town's trigger points, deterministically
(``pcsg-bench routes list --suite town05-long-like --json`` lists them). Changing any of this
changes the benchmark: it needs a new benchmark version.
"""

from __future__ import annotations

from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.suites.registry import register_suite
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND, RouteSuite

__all__ = ["LONG", "SHORT"]

TOWN = "town05-like"


def _route(
    route_id: str,
    road: int,
    direction: int,
    lane: int,
    s: float,
    turns: str,
    end_s: float,
) -> RouteSpec:
    return RouteSpec(
        route_id=route_id, town=TOWN, start=(road, direction, lane, s), turns=turns, end_s=end_s
    )


# fmt: off
LONG = (
    _route('town05-long-like/00', 23, 0, 0, 51.8, 'SRLR', 51.6),  # 549 m, 4 junctions
    _route('town05-long-like/01', 44, 1, 0, 59.9, 'SLLRRS', 55.7),  # 812 m, 6 junctions
    _route('town05-long-like/02', 30, 1, 0, 7.3, 'RRSSSRR', 89.6),  # 939 m, 7 junctions
    _route('town05-long-like/03', 52, 1, 0, 61.5, 'SRRSRSRR', 91.8),  # 1056 m, 8 junctions
    _route('town05-long-like/04', 48, 0, 0, 44.2, 'RSLRRLLL', 90.4),  # 1164 m, 8 junctions
    _route('town05-long-like/05', 49, 0, 0, 188.1, 'SSLLSSRRS', 93.9),  # 1233 m, 9 junctions
    _route('town05-long-like/06', 47, 0, 0, 78.9, 'LSLLRSRRRL', 107.8),  # 1368 m, 10 junctions
    _route('town05-long-like/07', 36, 1, 0, 91.6, 'SRRRSSRLLRRR', 77.9),  # 1504 m, 12 junctions
    _route('town05-long-like/08', 20, 0, 0, 29.1, 'RRRRRRRLRRLSRR', 107.8),  # 1741 m, 14 junctions
    _route('town05-long-like/09', 17, 0, 0, 73.1, 'RLRRRRRRRRRSSRSL', 81.4),  # 2052 m, 16 junctions
)
SHORT = (
    _route('town05-short-like/00', 47, 1, 0, 93.1, 'S', 41.4),  # 100 m
    _route('town05-short-like/01', 10, 0, 0, 59.5, 'S', 58.9),  # 115 m
    _route('town05-short-like/02', 62, 0, 1, 49.6, 'L', 33.3),  # 130 m
    _route('town05-short-like/03', 39, 0, 1, 82.1, 'S', 72.7),  # 145 m
    _route('town05-short-like/04', 18, 1, 1, 58.4, 'RS', 11.8),  # 174 m
    _route('town05-short-like/05', 21, 1, 0, 68.0, 'LR', 23.1),  # 189 m
    _route('town05-short-like/06', 11, 0, 0, 89.4, 'SR', 34.2),  # 204 m
    _route('town05-short-like/07', 21, 0, 1, 71.0, 'RS', 41.5),  # 204 m
    _route('town05-short-like/08', 25, 0, 1, 58.8, 'RR', 33.4),  # 219 m
    _route('town05-short-like/09', 15, 1, 0, 94.2, 'LS', 28.1),  # 234 m
    _route('town05-short-like/10', 20, 1, 0, 58.5, 'RS', 70.0),  # 248 m
    _route('town05-short-like/11', 55, 1, 1, 80.0, 'LL', 53.1),  # 264 m
    _route('town05-short-like/12', 26, 1, 0, 54.9, 'RR', 74.9),  # 267 m
    _route('town05-short-like/13', 33, 0, 0, 51.5, 'SL', 43.1),  # 293 m
    _route('town05-short-like/14', 9, 0, 0, 26.9, 'SL', 71.4),  # 308 m
    _route('town05-short-like/15', 22, 0, 1, 59.5, 'RRL', 61.0),  # 338 m
    _route('town05-short-like/16', 30, 0, 0, 56.7, 'SR', 124.0),  # 304 m
    _route('town05-short-like/17', 43, 1, 0, 92.8, 'LSR', 68.9),  # 367 m
    _route('town05-short-like/18', 19, 1, 1, 48.3, 'RRS', 70.1),  # 382 m
    _route('town05-short-like/19', 33, 1, 1, 87.6, 'RRR', 74.9),  # 372 m
    _route('town05-short-like/20', 58, 1, 0, 92.6, 'LRS', 72.7),  # 412 m
    _route('town05-short-like/21', 19, 0, 1, 48.7, 'LLR', 86.8),  # 412 m
    _route('town05-short-like/22', 22, 0, 1, 46.3, 'SRL', 90.7),  # 441 m
    _route('town05-short-like/23', 21, 0, 1, 33.6, 'RSS', 91.5),  # 456 m
    _route('town05-short-like/24', 43, 1, 1, 95.8, 'SLR', 74.9),  # 417 m
    _route('town05-short-like/25', 43, 0, 1, 78.0, 'SLS', 102.0),  # 471 m
    _route('town05-short-like/26', 30, 1, 1, 27.4, 'RSS', 142.0),  # 486 m
    _route('town05-short-like/27', 21, 0, 0, 63.7, 'RRRL', 77.9),  # 468 m
    _route('town05-short-like/28', 12, 0, 0, 77.0, 'RSRS', 77.9),  # 509 m
    _route('town05-short-like/29', 11, 0, 0, 91.9, 'RRRS', 93.9),  # 506 m
    _route('town05-short-like/30', 22, 1, 0, 44.9, 'LLLL', 74.9),  # 513 m
    _route('town05-short-like/31', 24, 1, 1, 59.1, 'RRSL', 117.6),  # 575 m
)
# fmt: on

register_suite(
    RouteSuite(
        "town05-long-like",
        "10 long routes (0.55-2.05 km, 12.4 km) in held-out town05-like, LB1.0 scenarios",
        LONG,
        with_scenarios=True,
        background=LB1_BACKGROUND,
    )
)
register_suite(
    RouteSuite(
        "town05-short-like",
        "32 short routes (100-575 m) in held-out town05-like, LB1.0 scenarios",
        SHORT,
        with_scenarios=True,
        background=LB1_BACKGROUND,
    )
)
