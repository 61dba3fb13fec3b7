"""CARLA leaderboard 1.0 driving metrics as pure functions (no I/O, no simulator).

Definitions (versioned as :data:`METRICS_VERSION`; ``docs/metrics.md``):

Per route i
    * Route completion ``RC_i`` [%] comes from the environment, which also applies the success
      rule (RC > 99 % and the ego within 10 m of the goal ⇒ the route is *completed* and RC is set
      to 100). :func:`route_scores` takes RC as given and only forces 100 when ``completed``.
    * Infraction penalty ``P_i`` starts at 1 and is multiplied once per infraction by
      pedestrian collision 0.50, vehicle collision 0.60 (cyclists are vehicles), static/layout
      collision 0.65, red light 0.70, stop sign 0.80. Off-road applies once, at the end:
      ``P_i *= 1 - pct_offroad / 100``. Route deviation, blocked and timeout carry no factor:
      they end the route, so RC stops growing.
    * Driving score ``DS_i = max(RC_i * P_i, 0)``.

Over the routes of one evaluation (one seed)
    * ``DS = mean_i DS_i`` (not mean RC × mean IS), ``RC = mean_i RC_i``, ``IS = mean_i P_i``,
      each with the N−1 (sample) standard deviation over routes.
    * Infractions per km are *pooled*: ``Σ_i count_i / Σ_i driven_km_i`` with
      ``driven_km_i = RC_i / 100 × L_i / 1000`` — TransFuser's result parser. (LB1.0's own
      ``statistics_manager`` summed per-route rates and, in the 0.9.10 release, forgot the /100;
      neither is reproduced.) ``L_i`` is ``meta.route_length`` of the record, which pcsg-bench
      fills with the *dense* route length (the polyline the ego must follow, as LB1.0's
      ``compute_route_length`` does over the interpolated trajectory).
    * The pooled driven distance is floored at :data:`MIN_DRIVEN_KM` (1 m, LB1.0's own per-route
      floor) so an agent that never moves still gets finite rates.
    * Off-road is also reported as TransFuser reports it: the pooled percentage of driven distance
      spent outside the route lanes, ``100 × Σ_i offroad_m_i / Σ_i driven_m_i``.

Across evaluation seeds
    * Compute the globals per seed, then report mean ± N−1 std over seeds, as the paper does
      over 3 evaluation seeds. With one seed the std is undefined: :class:`MeanStd` holds 0 with
      ``n = 1`` (JSON has no NaN), and the leaderboard tables show "—" (an empty CSV cell).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, TypeVar

from pcsg_bench.core.events import (  # noqa: F401  (re-exported: the metrics' vocabulary)
    INFRACTION_KEYS,
    STATUS_AGENT_CRASHED,
    STATUS_AGENT_SETUP,
    STATUS_BLOCKED,
    STATUS_CATEGORIES,
    STATUS_CATEGORY,
    STATUS_COMPLETED,
    STATUS_DEVIATED,
    STATUS_FAILED,
    STATUS_SENSORS_INVALID,
    STATUS_SIMULATION_CRASHED,
    STATUS_TIMED_OUT,
)

METRICS_VERSION = "lb1.0-pooled-km/1"
"""Identifier of these definitions; bump it whenever a definition changes."""


PENALTY_COLLISION_PEDESTRIAN = 0.50
PENALTY_COLLISION_VEHICLE = 0.60
PENALTY_COLLISION_STATIC = 0.65
PENALTY_TRAFFIC_LIGHT = 0.70
PENALTY_STOP = 0.80

PENALTY_FACTORS: Mapping[str, float] = {
    "collisions_pedestrian": PENALTY_COLLISION_PEDESTRIAN,
    "collisions_vehicle": PENALTY_COLLISION_VEHICLE,
    "collisions_layout": PENALTY_COLLISION_STATIC,
    "red_light": PENALTY_TRAFFIC_LIGHT,
    "stop_infraction": PENALTY_STOP,
}
"""Multiplicative factor applied to the penalty once per infraction of that kind."""

MIN_DRIVEN_KM = 0.001
"""Floor on the pooled driven distance [km] (LB1.0's per-route floor, 1 m)."""


def _check_pct(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or not 0.0 <= value <= 100.0:
        raise ValueError(f"{name} must be a percentage in [0, 100], got {value!r}")
    return value


def _check_counts(infraction_counts: Mapping[str, int]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for key, value in infraction_counts.items():
        if key not in INFRACTION_KEYS:
            raise ValueError(f"unknown infraction key {key!r}; expected one of {INFRACTION_KEYS}")
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"infraction count {key!r} must be a non-negative int, got {value!r}")
        counts[key] = value
    return counts


def infraction_penalty(infraction_counts: Mapping[str, int], outside_lanes_pct: float) -> float:
    """LB1.0 infraction penalty P of one route.

    Args:
        infraction_counts: number of infractions per LB1.0 key; keys without a factor
            (off-road, deviation, timeout, blocked) are accepted and ignored, missing keys are 0.
        outside_lanes_pct: percentage [0, 100] of the driven distance spent outside the route
            lanes; applied once as ``1 - pct/100``.

    Returns:
        P in [0, 1].

    Raises:
        ValueError: on an unknown key, a negative or non-int count, or a pct outside [0, 100].
    """
    counts = _check_counts(infraction_counts)
    pct = _check_pct("outside_lanes_pct", outside_lanes_pct)
    penalty = 1.0
    for key, factor in PENALTY_FACTORS.items():
        penalty *= factor ** counts.get(key, 0)
    return penalty * (1.0 - pct / 100.0)


def route_scores(
    route_completion_pct: float,
    infraction_counts: Mapping[str, int],
    outside_lanes_pct: float,
    completed: bool,
) -> dict[str, float]:
    """LB1.0 scores of one route: ``score_route`` (RC), ``score_penalty`` (P), ``score_composed`` (DS).

    The success rule (RC > 99 % and within 10 m of the goal) is the environment's: it passes the
    RC it measured and ``completed``. A completed route scores RC = 100, as LB1.0's
    ``ROUTE_COMPLETED`` event does.

    Args:
        route_completion_pct: measured route completion [%], in [0, 100].
        infraction_counts: infractions per LB1.0 key (see :func:`infraction_penalty`).
        outside_lanes_pct: off-road percentage of the driven distance [%].
        completed: whether the environment declared the route completed.

    Returns:
        ``{"score_route": RC, "score_penalty": P, "score_composed": max(RC * P, 0)}``.

    Raises:
        ValueError: on out-of-range inputs, or ``completed`` with RC ≤ 99 (contradicts the rule).
    """
    rc = _check_pct("route_completion_pct", route_completion_pct)
    if completed:
        if rc <= 99.0:
            raise ValueError(
                f"a completed route needs RC > 99 % (the success rule), got RC = {rc!r}"
            )
        rc = 100.0
    penalty = infraction_penalty(infraction_counts, outside_lanes_pct)
    return {"score_route": rc, "score_penalty": penalty, "score_composed": max(rc * penalty, 0.0)}


def driven_km(route_completion_pct: float, route_length_m: float) -> float:
    """Distance credited as driven on one route, ``RC/100 × L/1000`` [km] (TransFuser's parser)."""
    rc = _check_pct("route_completion_pct", route_completion_pct)
    length = float(route_length_m)
    if not math.isfinite(length) or length < 0.0:
        raise ValueError(f"route_length_m must be finite and >= 0, got {route_length_m!r}")
    return rc / 100.0 * length / 1000.0


def mean(values: Sequence[float]) -> float:
    """Arithmetic mean; raises ValueError on an empty sequence."""
    if len(values) == 0:
        raise ValueError("mean of an empty sequence")
    return math.fsum(values) / len(values)


def sample_std(values: Sequence[float]) -> float:
    """N−1 (sample) standard deviation; 0.0 for a single value, ValueError when empty."""
    n = len(values)
    if n == 0:
        raise ValueError("standard deviation of an empty sequence")
    if n == 1:
        return 0.0
    mu = mean(values)
    return math.sqrt(math.fsum((v - mu) ** 2 for v in values) / (n - 1))


@dataclass(frozen=True)
class RouteOutcome:
    """The scoring-relevant view of one finished route (one route × one seed).

    Attributes:
        route_id: route identifier within the suite.
        seed: evaluation seed the route was run with.
        status: LB1.0 status string (a key of :data:`STATUS_CATEGORY`).
        route_completion_pct: RC [%] as scored (100 when completed).
        score_penalty: infraction penalty P in [0, 1].
        score_composed: driving score DS = max(RC × P, 0) [%].
        route_length_m: route length L used for driven distance [m] (dense length in pcsg-bench).
        infraction_counts: count per LB1.0 key (all nine keys present).
        offroad_m: distance driven outside the route lanes [m].
    """

    route_id: str
    seed: int
    status: str
    route_completion_pct: float
    score_penalty: float
    score_composed: float
    route_length_m: float
    infraction_counts: Mapping[str, int]
    offroad_m: float = 0.0

    def __post_init__(self) -> None:
        if self.status not in STATUS_CATEGORY:
            raise ValueError(f"route {self.route_id!r}: unknown status {self.status!r}")
        _check_pct(f"route {self.route_id!r}: route_completion_pct", self.route_completion_pct)
        if not 0.0 <= float(self.score_penalty) <= 1.0:
            raise ValueError(
                f"route {self.route_id!r}: score_penalty must be in [0, 1], got {self.score_penalty!r}"
            )
        if not math.isfinite(self.route_length_m) or self.route_length_m < 0.0:
            raise ValueError(f"route {self.route_id!r}: bad route_length_m {self.route_length_m!r}")
        if not math.isfinite(self.offroad_m) or self.offroad_m < 0.0:
            raise ValueError(f"route {self.route_id!r}: bad offroad_m {self.offroad_m!r}")
        counts = _check_counts(self.infraction_counts)
        object.__setattr__(
            self, "infraction_counts", {k: counts.get(k, 0) for k in INFRACTION_KEYS}
        )

    @property
    def driven_km(self) -> float:
        """``RC/100 × L/1000`` [km]."""
        return driven_km(self.route_completion_pct, self.route_length_m)


@dataclass(frozen=True)
class MeanStd:
    """Mean and N−1 standard deviation of one metric over ``n`` samples (routes or seeds)."""

    mean: float
    std: float
    n: int

    def to_json(self) -> dict[str, float | int]:
        """``{"mean", "std", "n"}``."""
        return {"mean": self.mean, "std": self.std, "n": self.n}


@dataclass(frozen=True)
class GlobalMetrics:
    """Leaderboard globals over a set of routes (normally the routes of one seed).

    Attributes:
        n_routes: number of route records aggregated.
        driving_score: mean and std over routes of DS_i [%].
        route_completion: mean and std over routes of RC_i [%].
        infraction_score: mean and std over routes of P_i.
        driven_km: Σ_i RC_i/100 × L_i/1000, before the :data:`MIN_DRIVEN_KM` floor [km].
        route_km: Σ_i L_i/1000 [km].
        infraction_counts: Σ_i count_i per LB1.0 key.
        per_km: pooled Σ_i count_i / max(Σ_i driven_km_i, MIN_DRIVEN_KM) per LB1.0 key [1/km].
        offroad_pct: pooled 100 × Σ_i offroad_m_i / driven metres [%] (TransFuser's off-road).
        status_counts: routes per status category (:data:`STATUS_CATEGORIES`).
    """

    n_routes: int
    driving_score: MeanStd
    route_completion: MeanStd
    infraction_score: MeanStd
    driven_km: float
    route_km: float
    infraction_counts: Mapping[str, int]
    per_km: Mapping[str, float]
    offroad_pct: float
    status_counts: Mapping[str, int] = field(default_factory=dict)

    @property
    def status_fractions(self) -> dict[str, float]:
        """Fraction of routes per status category (sums to 1)."""
        return {c: self.status_counts.get(c, 0) / self.n_routes for c in STATUS_CATEGORIES}

    def flat(self) -> dict[str, float]:
        """Scalar metrics by name — the names used in the ``aggregated`` block and the reports."""
        out = {
            "driving_score": self.driving_score.mean,
            "route_completion": self.route_completion.mean,
            "infraction_score": self.infraction_score.mean,
        }
        out.update({f"{k}_per_km": v for k, v in self.per_km.items()})
        out["offroad_pct"] = self.offroad_pct
        out.update({f"status_{k}": v for k, v in self.status_fractions.items()})
        return out

    def to_json(self) -> dict:
        """JSON-ready dict (the ``per_seed`` entries of results.json)."""
        return {
            "n_routes": self.n_routes,
            "driving_score": self.driving_score.to_json(),
            "route_completion": self.route_completion.to_json(),
            "infraction_score": self.infraction_score.to_json(),
            "driven_km": self.driven_km,
            "route_km": self.route_km,
            "infraction_counts": dict(self.infraction_counts),
            "per_km": dict(self.per_km),
            "offroad_pct": self.offroad_pct,
            "status_counts": {c: self.status_counts.get(c, 0) for c in STATUS_CATEGORIES},
            "status_fractions": self.status_fractions,
        }


FLAT_METRIC_NAMES: tuple[str, ...] = (
    "driving_score",
    "route_completion",
    "infraction_score",
    *(f"{k}_per_km" for k in INFRACTION_KEYS),
    "offroad_pct",
    *(f"status_{c}" for c in STATUS_CATEGORIES),
)
"""Names of :meth:`GlobalMetrics.flat`, in a stable order."""


def mean_std(values: Sequence[float]) -> MeanStd:
    """:class:`MeanStd` of ``values`` (mean, N−1 std, n); ValueError when empty."""
    return MeanStd(mean=mean(values), std=sample_std(values), n=len(values))


def global_metrics(outcomes: Sequence[RouteOutcome]) -> GlobalMetrics:
    """Leaderboard globals over ``outcomes`` (see the module docstring for the definitions).

    Args:
        outcomes: the routes to aggregate; normally all routes of one seed. Records of several
            seeds may be passed together (that is LB1.0's view with repetitions).

    Returns:
        The :class:`GlobalMetrics`.

    Raises:
        ValueError: when ``outcomes`` is empty.
    """
    if len(outcomes) == 0:
        raise ValueError("global metrics need at least one route outcome")
    total_driven = math.fsum(o.driven_km for o in outcomes)
    pooled_km = max(total_driven, MIN_DRIVEN_KM)
    counts = {k: sum(o.infraction_counts[k] for o in outcomes) for k in INFRACTION_KEYS}
    status_counts = dict.fromkeys(STATUS_CATEGORIES, 0)
    for o in outcomes:
        status_counts[STATUS_CATEGORY[o.status]] += 1
    return GlobalMetrics(
        n_routes=len(outcomes),
        driving_score=mean_std([o.score_composed for o in outcomes]),
        route_completion=mean_std([o.route_completion_pct for o in outcomes]),
        infraction_score=mean_std([o.score_penalty for o in outcomes]),
        driven_km=total_driven,
        route_km=math.fsum(o.route_length_m for o in outcomes) / 1000.0,
        infraction_counts=counts,
        per_km={k: counts[k] / pooled_km for k in INFRACTION_KEYS},
        offroad_pct=100.0 * math.fsum(o.offroad_m for o in outcomes) / (1000.0 * pooled_km),
        status_counts=status_counts,
    )


_Outcome = TypeVar("_Outcome", bound="_Seeded")


class _Seeded(Protocol):
    seed: int


def group_by_seed(outcomes: Iterable[_Outcome]) -> dict[int, list[_Outcome]]:
    """Route outcomes (anything with a ``seed``) per evaluation seed, in ascending seed order.

    Raises:
        ValueError: when ``outcomes`` is empty.
    """
    groups: dict[int, list[_Outcome]] = {}
    for o in outcomes:
        groups.setdefault(o.seed, []).append(o)
    if not groups:
        raise ValueError("metrics by seed need at least one route outcome")
    return {seed: groups[seed] for seed in sorted(groups)}


def aggregate_flat(
    flats: Sequence[Mapping[str, float]], names: Sequence[str]
) -> dict[str, MeanStd]:
    """Mean ± N−1 std over seeds of the metrics ``names`` of each seed's ``flat()`` dict.

    Raises:
        ValueError: when ``flats`` is empty.
    """
    if not flats:
        raise ValueError("aggregating over seeds needs at least one seed")
    return {name: mean_std([f[name] for f in flats]) for name in names}


def metrics_by_seed(outcomes: Iterable[RouteOutcome]) -> dict[int, GlobalMetrics]:
    """Globals of each evaluation seed, keyed by seed in ascending order.

    Raises:
        ValueError: when ``outcomes`` is empty.
    """
    return {seed: global_metrics(group) for seed, group in group_by_seed(outcomes).items()}


def aggregate_seeds(per_seed: Mapping[int, GlobalMetrics]) -> dict[str, MeanStd]:
    """Mean ± N−1 std over seeds of every :data:`FLAT_METRIC_NAMES` metric (std 0 for one seed).

    Raises:
        ValueError: when ``per_seed`` is empty.
    """
    return aggregate_flat([g.flat() for g in per_seed.values()], FLAT_METRIC_NAMES)
