"""Known-answer tests of the LB1.0 metrics (pcsg_bench.leaderboard.metrics)."""

from __future__ import annotations

import math

import pytest

from pcsg_bench.leaderboard import metrics as m
from pcsg_bench.leaderboard.metrics import (
    INFRACTION_KEYS,
    RouteOutcome,
    aggregate_seeds,
    global_metrics,
    infraction_penalty,
    metrics_by_seed,
    route_scores,
    sample_std,
)


def outcome(
    rc: float,
    p: float = 1.0,
    *,
    length: float = 1000.0,
    counts: dict[str, int] | None = None,
    status: str = m.STATUS_COMPLETED,
    seed: int = 0,
    route_id: str = "r",
    offroad_m: float = 0.0,
) -> RouteOutcome:
    return RouteOutcome(
        route_id=route_id,
        seed=seed,
        status=status,
        route_completion_pct=rc,
        score_penalty=p,
        score_composed=max(rc * p, 0.0),
        route_length_m=length,
        infraction_counts=counts or {},
        offroad_m=offroad_m,
    )


def test_constants_are_the_reference_values():
    assert m.PENALTY_FACTORS == {
        "collisions_pedestrian": 0.50,
        "collisions_vehicle": 0.60,
        "collisions_layout": 0.65,
        "red_light": 0.70,
        "stop_infraction": 0.80,
    }
    assert INFRACTION_KEYS == (
        "collisions_pedestrian",
        "collisions_vehicle",
        "collisions_layout",
        "red_light",
        "stop_infraction",
        "outside_route_lanes",
        "route_dev",
        "route_timeout",
        "vehicle_blocked",
    )


@pytest.mark.parametrize(
    ("key", "factor"),
    [
        ("collisions_pedestrian", 0.50),
        ("collisions_vehicle", 0.60),
        ("collisions_layout", 0.65),
        ("red_light", 0.70),
        ("stop_infraction", 0.80),
    ],
)
def test_each_penalty_factor(key, factor):
    s = route_scores(80.0, {key: 1}, 0.0, completed=False)
    assert s["score_route"] == 80.0
    assert s["score_penalty"] == pytest.approx(factor, abs=1e-15)
    assert s["score_composed"] == pytest.approx(80.0 * factor, abs=1e-12)
    assert infraction_penalty({key: 3}, 0.0) == pytest.approx(factor**3, abs=1e-15)


def test_multiple_infractions_multiply():
    # 1 pedestrian, 2 vehicles, 1 red light: 0.5 * 0.6 * 0.6 * 0.7 = 0.126
    counts = {"collisions_pedestrian": 1, "collisions_vehicle": 2, "red_light": 1}
    assert infraction_penalty(counts, 0.0) == pytest.approx(0.126, abs=1e-15)
    everything = {k: 1 for k in m.PENALTY_FACTORS}
    assert infraction_penalty(everything, 0.0) == pytest.approx(0.5 * 0.6 * 0.65 * 0.7 * 0.8)


def test_offroad_factor_applies_once_at_the_end():
    assert infraction_penalty({}, 25.0) == pytest.approx(0.75)
    assert infraction_penalty({}, 100.0) == 0.0
    counts = {"collisions_vehicle": 1, "red_light": 1}
    assert infraction_penalty(counts, 10.0) == pytest.approx(0.6 * 0.7 * 0.9)
    # The off-road count itself and the route-ending infractions carry no factor.
    no_factor = {"outside_route_lanes": 3, "route_dev": 1, "route_timeout": 1, "vehicle_blocked": 1}
    assert infraction_penalty(no_factor, 0.0) == 1.0


def test_route_scores_completion_rule_and_validation():
    s = route_scores(99.4, {}, 0.0, completed=True)
    assert s == {"score_route": 100.0, "score_penalty": 1.0, "score_composed": 100.0}
    assert route_scores(99.4, {}, 0.0, completed=False)["score_route"] == 99.4
    with pytest.raises(ValueError, match="RC > 99"):
        route_scores(98.0, {}, 0.0, completed=True)
    with pytest.raises(ValueError, match="route_completion_pct"):
        route_scores(100.5, {}, 0.0, completed=False)
    with pytest.raises(ValueError, match="outside_lanes_pct"):
        route_scores(50.0, {}, -1.0, completed=False)
    with pytest.raises(ValueError, match="unknown infraction key"):
        route_scores(50.0, {"speeding": 1}, 0.0, completed=False)
    with pytest.raises(ValueError, match="non-negative int"):
        route_scores(50.0, {"red_light": -1}, 0.0, completed=False)
    with pytest.raises(ValueError, match="non-negative int"):
        route_scores(50.0, {"red_light": 1.0}, 0.0, completed=False)


def test_ds_is_mean_of_route_products_not_product_of_means():
    routes = [outcome(100.0, 0.5), outcome(50.0, 1.0)]
    g = global_metrics(routes)
    assert g.driving_score.mean == pytest.approx(50.0)
    assert g.route_completion.mean == pytest.approx(75.0)
    assert g.infraction_score.mean == pytest.approx(0.75)
    # mean RC x mean IS would give 56.25: the two definitions differ on this example.
    assert g.route_completion.mean * g.infraction_score.mean == pytest.approx(56.25)
    assert g.driving_score.std == 0.0
    assert g.route_completion.std == pytest.approx(math.sqrt(2 * 25.0**2))  # N-1
    assert g.infraction_score.std == pytest.approx(math.sqrt(2 * 0.25**2))


def test_sample_std():
    assert sample_std([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]) == pytest.approx(math.sqrt(32 / 7))
    assert sample_std([3.0]) == 0.0
    with pytest.raises(ValueError):
        sample_std([])


def test_per_km_is_pooled_over_driven_km():
    # A: 1 km route fully driven, 1 collision. B: 1 km route, 10 % driven (0.1 km), 1 collision.
    a = outcome(100.0, 0.6, counts={"collisions_vehicle": 1})
    b = outcome(10.0, 0.6, counts={"collisions_vehicle": 1})
    g = global_metrics([a, b])
    assert g.driven_km == pytest.approx(1.1)
    assert g.route_km == pytest.approx(2.0)
    assert g.infraction_counts["collisions_vehicle"] == 2
    assert g.per_km["collisions_vehicle"] == pytest.approx(2 / 1.1)
    # The mean of per-route rates would be (1/1 + 1/0.1) / 2 = 5.5.
    assert g.per_km["collisions_vehicle"] != pytest.approx(5.5)
    assert g.per_km["red_light"] == 0.0


def test_per_km_uses_rc_over_100():
    # 500 m route, 40 % completed -> 0.2 km; 1 red light -> 5 per km (LB1.0's bug would give 0.05).
    g = global_metrics([outcome(40.0, 0.7, length=500.0, counts={"red_light": 1})])
    assert g.per_km["red_light"] == pytest.approx(5.0)


def test_zero_driven_km_is_guarded():
    g = global_metrics([outcome(0.0, 0.5, counts={"collisions_pedestrian": 1})])
    assert g.driven_km == 0.0
    assert g.per_km["collisions_pedestrian"] == pytest.approx(1 / m.MIN_DRIVEN_KM)
    assert g.per_km["collisions_vehicle"] == 0.0
    assert all(math.isfinite(v) for v in g.per_km.values())


def test_offroad_pct_is_pooled_over_driven_distance():
    a = outcome(100.0, 0.95, offroad_m=50.0, counts={"outside_route_lanes": 1})
    b = outcome(10.0, 0.5, offroad_m=50.0, counts={"outside_route_lanes": 1})
    g = global_metrics([a, b])
    assert g.offroad_pct == pytest.approx(100.0 * 100.0 / 1100.0)
    assert g.per_km["outside_route_lanes"] == pytest.approx(2 / 1.1)


def test_status_fractions():
    routes = [
        outcome(100.0, status=m.STATUS_COMPLETED),
        outcome(30.0, status=m.STATUS_DEVIATED, counts={"route_dev": 1}),
        outcome(20.0, status=m.STATUS_BLOCKED, counts={"vehicle_blocked": 1}),
        outcome(60.0, status=m.STATUS_TIMED_OUT, counts={"route_timeout": 1}),
        outcome(5.0, status=m.STATUS_AGENT_CRASHED),
        outcome(5.0, status=m.STATUS_BLOCKED, counts={"vehicle_blocked": 1}),
        outcome(0.0, status=m.STATUS_FAILED),
        outcome(0.0, status=m.STATUS_SIMULATION_CRASHED),
    ]
    g = global_metrics(routes)
    assert g.status_counts == {
        "completed": 1,
        "deviated": 1,
        "blocked": 2,
        "timed_out": 1,
        "agent_error": 1,
        "failed": 2,
    }
    assert g.status_fractions["blocked"] == pytest.approx(0.25)
    assert sum(g.status_fractions.values()) == pytest.approx(1.0)
    assert g.flat()["status_deviated"] == pytest.approx(0.125)
    with pytest.raises(ValueError, match="unknown status"):
        outcome(10.0, status="Perfect")


def test_seeds_mean_and_std():
    # Two routes per seed; per-seed DS = 40, 50, 60 -> mean 50, N-1 std 10.
    routes = []
    for seed, ds in ((0, 40.0), (1, 50.0), (2, 60.0)):
        routes.append(outcome(ds + 10.0, 1.0, seed=seed, route_id="a"))
        routes.append(outcome(ds - 10.0, 1.0, seed=seed, route_id="b"))
    per_seed = metrics_by_seed(reversed(routes))
    assert list(per_seed) == [0, 1, 2]
    assert [g.driving_score.mean for g in per_seed.values()] == pytest.approx([40.0, 50.0, 60.0])
    agg = aggregate_seeds(per_seed)
    assert agg["driving_score"].mean == pytest.approx(50.0)
    assert agg["driving_score"].std == pytest.approx(10.0)
    assert agg["driving_score"].n == 3
    assert agg["infraction_score"].mean == 1.0 and agg["infraction_score"].std == 0.0
    assert set(agg) == set(m.FLAT_METRIC_NAMES)
    one = aggregate_seeds({7: per_seed[1]})
    assert one["driving_score"].mean == pytest.approx(50.0) and one["driving_score"].std == 0.0


def test_empty_inputs_raise():
    with pytest.raises(ValueError):
        global_metrics([])
    with pytest.raises(ValueError):
        metrics_by_seed([])
    with pytest.raises(ValueError):
        aggregate_seeds({})
