"""The evaluation suites on the held-out ``town05-like`` (registered when imported).

* ``town05-long-like``: 10 routes of 0.55–2.05 km (12.4 km in all), like CARLA's Town05 Long
  (10 routes, 531–2101 m, 12.3 km), each through junctions of several control types and with
  scenarios S1 (obstacles), S3 (occluded pedestrian), S4 (cyclist after a turn), S7–S9 (red-light
  runners) and S10 (crossing traffic at an unsignalised junction).
* ``town05-short-like``: 32 routes of 100–575 m with one or two scenarios each, like Town05 Short.

The routes and their scenarios are fixed data: ``(road, direction, lane, s)`` start, the movement
at each junction, the distance into the last road, and scenario anchors (route metres or
junction index). ``scripts/generate_town05_suites.py`` documents how they were chosen.
Changing any of them changes the benchmark: it would need a new suite name.
"""

from __future__ import annotations

from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.suites.registry import register_suite
from pcsg_bench.envs.suites.suite import RouteSuite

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
    scenarios: list[dict],
) -> RouteSpec:
    return RouteSpec(
        route_id=route_id,
        town=TOWN,
        start=(road, direction, lane, s),
        turns=turns,
        end_s=end_s,
        scenarios=tuple(scenarios),
    )


# fmt: off
LONG = (
    _route('town05-long-like/00', 23, 0, 0, 51.8, 'SRLR', 51.6, [{'type': 'S1', 'at': 39.0}, {'type': 'S3', 'at': 165.5}, {'type': 'S4', 'junction': 1}, {'type': 'S10', 'junction': 2}, {'type': 'S7', 'junction': 3}]),  # 549 m, 4 junctions
    _route('town05-long-like/01', 44, 1, 0, 59.9, 'SLLRRS', 55.7, [{'type': 'S3', 'at': 35.0}, {'type': 'S4', 'junction': 1}, {'type': 'S9', 'junction': 2}, {'type': 'S10', 'junction': 3}, {'type': 'S1', 'at': 556.0}, {'type': 'S10', 'junction': 5}]),  # 812 m, 6 junctions
    _route('town05-long-like/02', 30, 1, 0, 7.3, 'RRSSSRR', 89.6, [{'type': 'S3', 'at': 43.0}, {'type': 'S1', 'at': 143.5}, {'type': 'S10', 'junction': 2}, {'type': 'S10', 'junction': 3}, {'type': 'S4', 'junction': 5}]),  # 939 m, 7 junctions
    _route('town05-long-like/03', 52, 1, 0, 61.5, 'SRRSRSRR', 91.8, [{'type': 'S9', 'junction': 0}, {'type': 'S3', 'at': 116.5}, {'type': 'S1', 'at': 243.0}, {'type': 'S8', 'junction': 2}, {'type': 'S10', 'junction': 3}, {'type': 'S4', 'junction': 4}, {'type': 'S10', 'junction': 5}, {'type': 'S7', 'junction': 6}]),  # 1056 m, 8 junctions
    _route('town05-long-like/04', 48, 0, 0, 44.2, 'RSLRRLLL', 90.4, [{'type': 'S3', 'at': 42.5}, {'type': 'S10', 'junction': 1}, {'type': 'S8', 'junction': 2}, {'type': 'S4', 'junction': 3}, {'type': 'S1', 'at': 593.0}, {'type': 'S10', 'junction': 5}, {'type': 'S9', 'junction': 6}]),  # 1164 m, 8 junctions
    _route('town05-long-like/05', 49, 0, 0, 188.1, 'SSLLSSRRS', 93.9, [{'type': 'S10', 'junction': 0}, {'type': 'S1', 'at': 117.5}, {'type': 'S3', 'at': 260.5}, {'type': 'S4', 'junction': 2}, {'type': 'S8', 'junction': 3}, {'type': 'S10', 'junction': 4}, {'type': 'S9', 'junction': 5}, {'type': 'S7', 'junction': 6}]),  # 1233 m, 9 junctions
    _route('town05-long-like/06', 47, 0, 0, 78.9, 'LSLLRSRRRL', 107.8, [{'type': 'S8', 'junction': 0}, {'type': 'S1', 'at': 146.5}, {'type': 'S3', 'at': 287.0}, {'type': 'S4', 'junction': 3}, {'type': 'S10', 'junction': 4}, {'type': 'S10', 'junction': 5}]),  # 1368 m, 10 junctions
    _route('town05-long-like/07', 36, 1, 0, 91.6, 'SRRRSSRLLRRR', 77.9, [{'type': 'S10', 'junction': 0}, {'type': 'S3', 'at': 122.0}, {'type': 'S1', 'at': 247.5}, {'type': 'S7', 'junction': 2}, {'type': 'S10', 'junction': 4}, {'type': 'S4', 'junction': 6}]),  # 1504 m, 12 junctions
    _route('town05-long-like/08', 20, 0, 0, 29.1, 'RRRRRRRLRRLSRR', 107.8, [{'type': 'S7', 'junction': 0}, {'type': 'S1', 'at': 123.5}, {'type': 'S3', 'at': 227.0}, {'type': 'S4', 'junction': 3}, {'type': 'S10', 'junction': 7}, {'type': 'S8', 'junction': 8}, {'type': 'S10', 'junction': 10}]),  # 1741 m, 14 junctions
    _route('town05-long-like/09', 17, 0, 0, 73.1, 'RLRRRRRRRRRSSRSL', 81.4, [{'type': 'S3', 'at': 129.0}, {'type': 'S4', 'junction': 1}, {'type': 'S10', 'junction': 2}, {'type': 'S1', 'at': 383.5}, {'type': 'S10', 'junction': 3}, {'type': 'S8', 'junction': 13}, {'type': 'S9', 'junction': 15}]),  # 2052 m, 16 junctions
)
SHORT = (
    _route('town05-short-like/00', 47, 1, 0, 93.1, 'S', 41.4, [{'type': 'S9', 'junction': 0}]),  # 100 m
    _route('town05-short-like/01', 10, 0, 0, 59.5, 'S', 58.9, [{'type': 'S9', 'junction': 0}]),  # 115 m
    _route('town05-short-like/02', 62, 0, 1, 49.6, 'L', 33.3, [{'type': 'S3', 'at': 37.0}]),  # 130 m
    _route('town05-short-like/03', 39, 0, 1, 82.1, 'S', 72.7, [{'type': 'S1', 'at': 108.3}]),  # 145 m
    _route('town05-short-like/04', 18, 1, 1, 58.4, 'RS', 11.8, [{'type': 'S1', 'at': 90.5}]),  # 174 m
    _route('town05-short-like/05', 21, 1, 0, 68.0, 'LR', 23.1, [{'type': 'S4', 'junction': 0}, {'type': 'S3', 'at': 106.0}]),  # 189 m
    _route('town05-short-like/06', 11, 0, 0, 89.4, 'SR', 34.2, [{'type': 'S10', 'junction': 0}, {'type': 'S3', 'at': 110.0}]),  # 204 m
    _route('town05-short-like/07', 21, 0, 1, 71.0, 'RS', 41.5, [{'type': 'S1', 'at': 92.0}]),  # 204 m
    _route('town05-short-like/08', 25, 0, 1, 58.8, 'RR', 33.4, [{'type': 'S3', 'at': 125.0}]),  # 219 m
    _route('town05-short-like/09', 15, 1, 0, 94.2, 'LS', 28.1, [{'type': 'S8', 'junction': 0}, {'type': 'S1', 'at': 118.0}]),  # 234 m
    _route('town05-short-like/10', 20, 1, 0, 58.5, 'RS', 70.0, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 100.0}]),  # 248 m
    _route('town05-short-like/11', 55, 1, 1, 80.0, 'LL', 53.1, [{'type': 'S8', 'junction': 0}, {'type': 'S3', 'at': 123.5}]),  # 264 m
    _route('town05-short-like/12', 26, 1, 0, 54.9, 'RR', 74.9, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 115.5}]),  # 267 m
    _route('town05-short-like/13', 33, 0, 0, 51.5, 'SL', 43.1, [{'type': 'S1', 'at': 39.0}, {'type': 'S3', 'at': 165.5}]),  # 293 m
    _route('town05-short-like/14', 9, 0, 0, 26.9, 'SL', 71.4, [{'type': 'S1', 'at': 49.0}, {'type': 'S3', 'at': 169.0}]),  # 308 m
    _route('town05-short-like/15', 22, 0, 1, 59.5, 'RRL', 61.0, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 95.5}]),  # 338 m
    _route('town05-short-like/16', 30, 0, 0, 56.7, 'SR', 124.0, [{'type': 'S8', 'junction': 0}, {'type': 'S3', 'at': 115.5}]),  # 304 m
    _route('town05-short-like/17', 43, 1, 0, 92.8, 'LSR', 68.9, [{'type': 'S4', 'junction': 0}, {'type': 'S3', 'at': 113.5}]),  # 367 m
    _route('town05-short-like/18', 19, 1, 1, 48.3, 'RRS', 70.1, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 119.0}]),  # 382 m
    _route('town05-short-like/19', 33, 1, 1, 87.6, 'RRR', 74.9, [{'type': 'S1', 'at': 99.0}, {'type': 'S3', 'at': 221.0}]),  # 372 m
    _route('town05-short-like/20', 58, 1, 0, 92.6, 'LRS', 72.7, [{'type': 'S4', 'junction': 0}, {'type': 'S3', 'at': 117.5}]),  # 412 m
    _route('town05-short-like/21', 19, 0, 1, 48.7, 'LLR', 86.8, [{'type': 'S4', 'junction': 0}, {'type': 'S3', 'at': 132.0}]),  # 412 m
    _route('town05-short-like/22', 22, 0, 1, 46.3, 'SRL', 90.7, [{'type': 'S10', 'junction': 0}, {'type': 'S1', 'at': 139.5}]),  # 441 m
    _route('town05-short-like/23', 21, 0, 1, 33.6, 'RSS', 91.5, [{'type': 'S1', 'at': 36.0}, {'type': 'S3', 'at': 129.0}]),  # 456 m
    _route('town05-short-like/24', 43, 1, 1, 95.8, 'SLR', 74.9, [{'type': 'S10', 'junction': 0}, {'type': 'S3', 'at': 128.5}]),  # 417 m
    _route('town05-short-like/25', 43, 0, 1, 78.0, 'SLS', 102.0, [{'type': 'S10', 'junction': 0}, {'type': 'S3', 'at': 134.0}]),  # 471 m
    _route('town05-short-like/26', 30, 1, 1, 27.4, 'RSS', 142.0, [{'type': 'S1', 'at': 123.0}, {'type': 'S3', 'at': 256.0}]),  # 486 m
    _route('town05-short-like/27', 21, 0, 0, 63.7, 'RRRL', 77.9, [{'type': 'S1', 'at': 100.0}, {'type': 'S3', 'at': 209.5}]),  # 468 m
    _route('town05-short-like/28', 12, 0, 0, 77.0, 'RSRS', 77.9, [{'type': 'S7', 'junction': 0}, {'type': 'S1', 'at': 110.0}]),  # 509 m
    _route('town05-short-like/29', 11, 0, 0, 91.9, 'RRRS', 93.9, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 98.5}]),  # 506 m
    _route('town05-short-like/30', 22, 1, 0, 44.9, 'LLLL', 74.9, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 121.5}]),  # 513 m
    _route('town05-short-like/31', 24, 1, 1, 59.1, 'RRSL', 117.6, [{'type': 'S4', 'junction': 0}, {'type': 'S1', 'at': 104.5}]),  # 575 m
)
# fmt: on

register_suite(
    RouteSuite(
        "town05-long-like",
        "10 long routes (0.55-2.05 km, 12.4 km) in held-out town05-like with scenarios",
        LONG,
    )
)
register_suite(
    RouteSuite(
        "town05-short-like",
        "32 short routes (100-575 m) in held-out town05-like with scenarios",
        SHORT,
    )
)
