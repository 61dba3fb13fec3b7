"""CARLA leaderboard 2.0 driving metrics on top of LB1.0's, as pure functions.

Definitions (leaderboard 2.0 ``statistics_manager.py``; ``docs/metrics.md`` §Leaderboard 2.0):

Per route i
    * RC is LB1.0's (the same criterion and success rule).
    * The penalty ``P2_i`` is LB1.0's ``P_i`` (pedestrian 0.50, vehicle 0.60, layout 0.65, red
      light 0.70, stop sign 0.80, off-road ``1 − pct/100``: LB2.0 keeps these factors) times
      0.70 per **scenario timeout** (``PENALTY_VALUE_DICT``) and, per **min-speed infraction**
      with percentage p (a route segment where the ego's mean speed was p % of the surrounding
      traffic's, p < 100: :mod:`pcsg_bench.envs.min_speed`), ``1 − (1 − 0.70) × (1 − p/100)``
      (``PENALTY_PERC_DICT``, a "decreases" criterion).
    * ``DS2_i = max(RC_i × P2_i, 0)``.
    * **Efficiency** (Bench2Drive): the mean of the route's 20 checkpoint values (the ego's mean
      speed in % of the surrounding traffic's, :mod:`pcsg_bench.envs.min_speed`; values above
      1000 dropped); a route that never reached its first checkpoint has none.
    * **Comfort** (Bench2Drive's "smoothness"): the fraction of the route's 2 s stretches inside
      nuPlan's comfort bounds (:mod:`pcsg_bench.envs.comfort`).
    * The route is a **success** (Bench2Drive's success rate, ``tools/merge_route_json.py``) when
      it is completed and every infraction list but ``min_speed_infractions`` is empty (LB1.0's
      and ``scenario_timeouts``; off-road driving counts, it has a message).

Over the routes of one evaluation seed and across seeds: as LB1.0's
(:mod:`pcsg_bench.leaderboard.metrics`): means with N−1 standard deviations, infractions per km
pooled over the driven km; efficiency and comfort are means over the routes that have them
(Bench2Drive skips the others), 0 when none has.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from pcsg_bench.core.events import LB2_INFRACTION_KEYS, parse_min_speed_message
from pcsg_bench.leaderboard.metrics import (
    MIN_DRIVEN_KM,
    MeanStd,
    aggregate_flat,
    driven_km,
    group_by_seed,
    mean_std,
)

__all__ = [
    "EFFICIENCY_MAX_PCT",
    "LB2_FLAT_METRIC_NAMES",
    "LB2_METRICS_VERSION",
    "PENALTY_MIN_SPEED",
    "PENALTY_SCENARIO_TIMEOUT",
    "Lb2Metrics",
    "Lb2Outcome",
    "aggregate_lb2_seeds",
    "lb2_global_metrics",
    "lb2_metrics_by_seed",
    "lb2_penalty_factor",
    "route_efficiency",
]

LB2_METRICS_VERSION = "lb2.0-b2d/1"
"""Identifier of these definitions (``meta.metrics_version_lb2``); bump it whenever one changes."""

PENALTY_SCENARIO_TIMEOUT = 0.70
"""LB2.0's factor per scenario timeout."""
PENALTY_MIN_SPEED = 0.70
"""LB2.0's min-speed value: a segment at p % of the traffic's speed multiplies the penalty by
``1 − (1 − 0.70) × (1 − p/100)``."""


EFFICIENCY_MAX_PCT = 1000.0
"""Bench2Drive drops efficiency checkpoints above this (a crawling background) [%]."""


def route_efficiency(checkpoints: Sequence[float] | None) -> float | None:
    """Bench2Drive's efficiency of one route: the mean of its checkpoint values up to
    :data:`EFFICIENCY_MAX_PCT` [%]; None without any."""
    kept = [v for v in checkpoints or () if v <= EFFICIENCY_MAX_PCT]
    return math.fsum(kept) / len(kept) if kept else None


def lb2_penalty_factor(infractions_lb2: Mapping[str, Sequence[str]]) -> float:
    """The factor LB2.0's own infractions add to a route's LB1.0 penalty.

    Args:
        infractions_lb2: :data:`~pcsg_bench.core.events.LB2_INFRACTION_KEYS` → their LB2.0
            messages (a min-speed message carries its percentage).

    Raises:
        ValueError: an unknown key, or a min-speed message not in LB2.0's format or not < 100 %.
    """
    unknown = sorted(set(infractions_lb2) - set(LB2_INFRACTION_KEYS))
    if unknown:
        raise ValueError(f"unknown LB2.0 infraction keys {unknown}; expected {LB2_INFRACTION_KEYS}")
    factor = PENALTY_SCENARIO_TIMEOUT ** len(infractions_lb2.get("scenario_timeouts", ()))
    for message in infractions_lb2.get("min_speed_infractions", ()):
        pct = parse_min_speed_message(message)
        if pct >= 100.0:
            raise ValueError(f"a min-speed infraction needs a percentage < 100: {message!r}")
        factor *= 1.0 - (1.0 - PENALTY_MIN_SPEED) * (1.0 - pct / 100.0)
    return factor


@dataclass(frozen=True)
class Lb2Outcome:
    """The LB2.0 scoring view of one finished route (one route × one seed).

    Attributes:
        route_id: Route identifier within the suite.
        seed: Evaluation seed.
        route_completion_pct: RC [%] as scored (LB1.0's).
        score_penalty: LB2.0 penalty P2 in [0, 1].
        score_composed: LB2.0 driving score DS2 [%].
        route_length_m: Route length L (dense) [m].
        infraction_counts: Count per LB2.0 key.
        success: Completed with no infraction but min-speed ones (Bench2Drive's success).
        efficiency: Bench2Drive's efficiency of the route [%], or None.
        comfort: Bench2Drive's comfort of the route [0, 1], or None.
    """

    route_id: str
    seed: int
    route_completion_pct: float
    score_penalty: float
    score_composed: float
    route_length_m: float
    infraction_counts: Mapping[str, int]
    success: bool
    efficiency: float | None = None
    comfort: float | None = None

    @property
    def driven_km(self) -> float:
        """``RC/100 × L/1000`` [km]."""
        return driven_km(self.route_completion_pct, self.route_length_m)


@dataclass(frozen=True)
class Lb2Metrics:
    """LB2.0 globals over a set of routes (normally the routes of one seed).

    Attributes:
        n_routes: Routes aggregated.
        driving_score: Mean and std over routes of DS2_i [%].
        infraction_score: Mean and std over routes of P2_i.
        success_rate: Successful routes (:attr:`Lb2Outcome.success`), in % of the routes [%].
        efficiency: Mean efficiency of the routes that have one (0 when none has) [%].
        comfort: Mean comfort of the routes that have one, in % (0 when none has) [%].
        infraction_counts: Σ_i count_i per LB2.0 key.
        per_km: Pooled Σ_i count_i / max(Σ_i driven km, 1 m) per LB2.0 key [1/km].
    """

    n_routes: int
    driving_score: MeanStd
    infraction_score: MeanStd
    success_rate: float
    infraction_counts: Mapping[str, int]
    per_km: Mapping[str, float]
    efficiency: float = 0.0
    comfort: float = 0.0

    def flat(self) -> dict[str, float]:
        """Scalar metrics by name (:data:`LB2_FLAT_METRIC_NAMES`)."""
        out = {
            "driving_score": self.driving_score.mean,
            "infraction_score": self.infraction_score.mean,
            "success_rate": self.success_rate,
            "efficiency": self.efficiency,
            "comfort": self.comfort,
        }
        out.update({f"{k}_per_km": v for k, v in self.per_km.items()})
        return out

    def to_json(self) -> dict:
        """JSON-ready dict (the ``scores_lb2.per_seed`` entries of results.json)."""
        return {
            "n_routes": self.n_routes,
            "driving_score": self.driving_score.to_json(),
            "infraction_score": self.infraction_score.to_json(),
            "success_rate": self.success_rate,
            "efficiency": self.efficiency,
            "comfort": self.comfort,
            "infraction_counts": dict(self.infraction_counts),
            "per_km": dict(self.per_km),
        }


LB2_FLAT_METRIC_NAMES: tuple[str, ...] = (
    "driving_score",
    "infraction_score",
    "success_rate",
    "efficiency",
    "comfort",
    *(f"{k}_per_km" for k in LB2_INFRACTION_KEYS),
)
"""Names of :meth:`Lb2Metrics.flat`, in a stable order."""


def lb2_global_metrics(outcomes: Sequence[Lb2Outcome]) -> Lb2Metrics:
    """LB2.0 globals over ``outcomes``.

    Raises:
        ValueError: When ``outcomes`` is empty.
    """
    if len(outcomes) == 0:
        raise ValueError("global metrics need at least one route outcome")
    pooled_km = max(math.fsum(o.driven_km for o in outcomes), MIN_DRIVEN_KM)
    counts = {k: sum(o.infraction_counts.get(k, 0) for o in outcomes) for k in LB2_INFRACTION_KEYS}
    efficiency = [o.efficiency for o in outcomes if o.efficiency is not None]
    comfort = [o.comfort for o in outcomes if o.comfort is not None]
    return Lb2Metrics(
        n_routes=len(outcomes),
        driving_score=mean_std([o.score_composed for o in outcomes]),
        infraction_score=mean_std([o.score_penalty for o in outcomes]),
        success_rate=100.0 * sum(o.success for o in outcomes) / len(outcomes),
        infraction_counts=counts,
        per_km={k: counts[k] / pooled_km for k in LB2_INFRACTION_KEYS},
        efficiency=math.fsum(efficiency) / len(efficiency) if efficiency else 0.0,
        comfort=100.0 * math.fsum(comfort) / len(comfort) if comfort else 0.0,
    )


def lb2_metrics_by_seed(outcomes: Iterable[Lb2Outcome]) -> dict[int, Lb2Metrics]:
    """LB2.0 globals of each evaluation seed, keyed by seed in ascending order.

    Raises:
        ValueError: When ``outcomes`` is empty.
    """
    return {seed: lb2_global_metrics(group) for seed, group in group_by_seed(outcomes).items()}


def aggregate_lb2_seeds(per_seed: Mapping[int, Lb2Metrics]) -> dict[str, MeanStd]:
    """Mean ± N−1 std over seeds of every :data:`LB2_FLAT_METRIC_NAMES` metric.

    Raises:
        ValueError: When ``per_seed`` is empty.
    """
    return aggregate_flat([g.flat() for g in per_seed.values()], LB2_FLAT_METRIC_NAMES)
