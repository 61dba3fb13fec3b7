"""Candidate scenario trigger points of a town: LB1.0's public trigger layout, by rule.

LB1.0 ships the trigger points of each CARLA town (``data/all_towns_traffic_scenarios_public.json``
in carla-simulator/leaderboard, branch ``leaderboard-1.0``). Town05 has 366 distinct ones: 260
listed for ``Scenario4`` (with ``Scenario1``) and 80 for ``Scenario3`` (with ``Scenario1``), 26 for
``Scenario1`` alone. Measured against Town05's lanes (its OpenDRIVE map as converted to SUMO's
``Town05.net.xml``; 17.36 km of driving lanes outside junctions, 150 lanes entering its 21
intersections; ``docs/metrics.md`` §Benchmark v3 gives the commands):

* the ``Scenario4`` points lie on junction approaches, 13-21 m (10th-90th percentile, median 19 m)
  before the lane enters the junction: 260 on 150 approach lanes, 1.73 per lane;
* the other 106 lie anywhere along the roads: 6.1 per km of driving lane.

Our towns have no such file, so their points are drawn by that rule, from a generator seeded by
the town's seed: on every lane that enters a junction, one point (a second with probability
0.73) 13-21 m before its stop line; on every road, points at a rate of 6.1 per km of lane,
uniformly along it. Each point is a position on a lane's centre line with the lane's heading.
Which scenario a point becomes is decided per route by the placement (:mod:`.placement`), as
LB1.0 and TransFuser's generator do with the public points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pcsg_bench.envs.road.town import Town

__all__ = ["APPROACH_RANGE", "MIDROAD_RATE", "TriggerPoints", "trigger_points"]

#: Distance before the stop line of a junction-approach point [m] (Town05: 10th-90th percentile).
APPROACH_RANGE = (13.0, 21.0)
#: Probability of a second point on an approach lane (Town05: 260 points on 150 lanes).
SECOND_APPROACH_POINT = 0.73
#: Points per km of road lane elsewhere (Town05: 106 on 17.36 km).
MIDROAD_RATE = 6.1
_SEED_TAG = 0x7A16  # the points' generator is (town seed, this tag): apart from the builder's


@dataclass(frozen=True)
class TriggerPoints:
    """A town's candidate trigger points.

    Attributes:
        x: Positions x (n,) [m].
        y: Positions y (n,) [m].
        yaw: Headings (n,) [rad].
        approach: Whether each lies on a junction approach (LB1.0's ``Scenario4`` points).
    """

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    approach: np.ndarray

    def __len__(self) -> int:
        return len(self.x)


@lru_cache(maxsize=16)
def trigger_points(town: Town) -> TriggerPoints:
    """The candidate trigger points of a town (deterministic, cached per process)."""
    rng = np.random.default_rng((town.spec.seed, _SEED_TAG))
    table, info = town.table, town.lane_info
    xs, ys, hs, approach = [], [], [], []

    def add(lane: int, s: float, on_approach: bool) -> None:
        x, y, h = table.pose(lane, float(np.clip(s, 0.0, table.length[lane])))
        xs.append(x), ys.append(y), hs.append(h), approach.append(on_approach)

    for road in town.roads:
        for direction in road.lanes:
            for chain in direction:
                length = float(sum(table.length[u] for u in chain))
                last = chain[-1]
                if info[last].ends_at is not None:
                    count = 1 + int(rng.random() < SECOND_APPROACH_POINT)
                    for d in rng.uniform(*APPROACH_RANGE, size=count):
                        add(*_at(town, chain, length - float(d)), True)
                for s in rng.uniform(0.0, length, size=rng.poisson(MIDROAD_RATE * length / 1000)):
                    add(*_at(town, chain, float(s)), False)
    return TriggerPoints(
        np.asarray(xs, np.float64),
        np.asarray(ys, np.float64),
        np.asarray(hs, np.float64),
        np.asarray(approach, bool),
    )


def _at(town: Town, chain: list[int], s: float) -> tuple[int, float]:
    """The lane of a chain and the distance along it at ``s`` metres along the chain."""
    s = max(s, 0.0)
    for uid in chain:
        length = float(town.table.length[uid])
        if s <= length or uid == chain[-1]:
            return uid, min(s, length)
        s -= length
    raise AssertionError("unreachable")


def angle_difference(a: np.ndarray, b: float) -> np.ndarray:
    """``|a - b|`` wrapped to [0, π] [rad]."""
    return np.abs((np.asarray(a) - b + math.pi) % (2.0 * math.pi) - math.pi)
