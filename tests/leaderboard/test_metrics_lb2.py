"""Leaderboard 2.0 scores: known answers for the penalty, the records' LB2.0 block and the
results' ``scores_lb2`` (leaderboard 2.0 ``statistics_manager.py``; docs/metrics.md)."""

from __future__ import annotations

import json

import pytest

from pcsg_bench.core.events import Event, make_event, min_speed_message
from pcsg_bench.leaderboard.metrics_lb2 import lb2_global_metrics, lb2_penalty_factor
from pcsg_bench.leaderboard.records import InconsistentScoresError, RouteRecord
from pcsg_bench.leaderboard.results import build_results
from tests.leaderboard.sample_records import VEH, record


def _min_speed(t: float, pct: float) -> Event:
    return make_event("min_speed_infractions", t, (0.0, 0.0), percentage=pct)


def test_penalty_factor_known_answers():
    assert lb2_penalty_factor({}) == 1.0
    assert lb2_penalty_factor({"scenario_timeouts": ["x", "y"]}) == pytest.approx(0.49)
    # A segment at 50 % of the traffic's speed: 1 - 0.3 * 0.5 = 0.85; at 0 %: 0.7.
    half = min_speed_message(50.0)
    assert lb2_penalty_factor({"min_speed_infractions": [half]}) == pytest.approx(0.85)
    both = {"min_speed_infractions": [half, min_speed_message(0.0)], "scenario_timeouts": ["t"]}
    assert lb2_penalty_factor(both) == pytest.approx(0.85 * 0.7 * 0.7)
    with pytest.raises(ValueError, match=r"unknown LB2\.0"):
        lb2_penalty_factor({"yield_emergency_vehicle_infractions": []})
    with pytest.raises(ValueError, match="min-speed message"):
        lb2_penalty_factor({"min_speed_infractions": ["Average speed is low"]})


def test_a_record_scores_lb2_on_top_of_lb1():
    """RC 60, one vehicle collision (0.6), a segment at 80 % (0.94), a scenario timeout (0.7)."""
    events = [
        make_event("collisions_vehicle", 3.0, (1.0, 1.0), VEH),
        _min_speed(40.0, 80.0),
        make_event("scenario_timeouts", 50.0, (2.0, 2.0)),
    ]
    r = record(0, rc=60.0, completed=False, events=events)
    assert r.scores.score_penalty == pytest.approx(0.6)  # LB1.0 ignores LB2.0's infractions
    assert r.infractions_lb2 == {
        "min_speed_infractions": ("Average speed is 80.0% of the surrounding traffic's one",),
        "scenario_timeouts": ("Agent timed out a scenario",),
    }
    assert r.scores_lb2.score_penalty == pytest.approx(0.6 * 0.94 * 0.7)
    assert r.scores_lb2.score_composed == pytest.approx(60.0 * 0.6 * 0.94 * 0.7)
    again = RouteRecord.from_json(json.loads(json.dumps(r.to_json())))
    assert again == r


def test_an_edited_lb2_penalty_does_not_load():
    data = record(0, events=[_min_speed(1.0, 50.0)]).to_json()
    data["scores_lb2"]["score_penalty"] = 1.0
    data["scores_lb2"]["score_composed"] = 100.0
    with pytest.raises(InconsistentScoresError, match=r"scores_lb2\.score_penalty"):
        RouteRecord.from_json(data)
    data = record(0).to_json()
    del data["scores_lb2"]
    with pytest.raises(ValueError, match="both or neither"):
        RouteRecord.from_json(data)


def test_a_record_without_lb2_scores_still_loads_and_has_no_lb2_view():
    data = record(0).to_json()
    del data["scores_lb2"], data["infractions_lb2"]
    r = RouteRecord.from_json(data)
    assert r.lb2_outcome() is None and "scores_lb2" not in r.to_json()
    doc = build_results([r], suite="mini", agent="agent_a", env_id="PCSGUrban-v0")
    assert "scores_lb2" not in doc


def test_success_is_completed_with_no_infraction_but_min_speed_ones():
    """Bench2Drive's success: a slow route still succeeds, a timed-out scenario does not."""
    clean = record(0, route_id="a").lb2_outcome()
    slow = record(1, route_id="b", events=[_min_speed(9.0, 99.0)]).lb2_outcome()
    crash = record(2, route_id="c", events=[make_event("collisions_vehicle", 3, (0, 0), VEH)])
    failed = record(3, route_id="d", rc=50.0, completed=False).lb2_outcome()
    stuck = record(4, route_id="e", events=[make_event("scenario_timeouts", 9.0, (0, 0))])
    offroad = record(5, route_id="f", offroad_m=5.0, offroad_pct=0.5).lb2_outcome()
    outcomes = [clean, slow, crash.lb2_outcome(), failed, stuck.lb2_outcome(), offroad]
    assert [o.success for o in outcomes] == [True, True, False, False, False, False]
    g = lb2_global_metrics(outcomes[:4])
    assert g.success_rate == 50.0
    # Pooled per km: 1 min-speed infraction over 3 × 1 km + 0.5 km driven.
    assert g.per_km["min_speed_infractions"] == pytest.approx(1 / 3.5)
    assert g.driving_score.mean == pytest.approx((100 + 100 * 0.997 + 60 + 50) / 4)


def test_results_hold_lb2_scores_per_seed_and_aggregated():
    records = [
        record(0, route_id="a", seed=0, events=[_min_speed(5.0, 50.0)]),
        record(1, route_id="a", seed=1),
    ]
    doc = build_results(records, suite="mini", agent="agent_a", env_id="PCSGUrban-v0")
    lb2 = doc["scores_lb2"]
    assert lb2["per_seed"]["0"]["driving_score"]["mean"] == pytest.approx(85.0)
    assert lb2["per_seed"]["1"]["success_rate"] == 100.0
    assert lb2["aggregated"]["driving_score"]["mean"] == pytest.approx(92.5)
    assert doc["aggregated"]["driving_score"]["mean"] == 100.0  # LB1.0's: no min-speed penalty


def test_efficiency_and_comfort_known_answers_and_round_trip():
    """Bench2Drive's efficiency drops checkpoints above 1000 %; both are means over the routes
    that have them."""
    a = record(0, efficiency_pct=[50.0, 150.0, 2000.0], comfort=0.5)
    b = record(1, route_id="b", efficiency_pct=[80.0], comfort=1.0)
    c = record(2, route_id="c", efficiency_pct=[], comfort=None)
    assert RouteRecord.from_json(json.loads(json.dumps(a.to_json()))) == a
    outcomes = [r.lb2_outcome() for r in (a, b, c)]
    assert [o.efficiency for o in outcomes] == [100.0, 80.0, None]
    g = lb2_global_metrics(outcomes)
    assert g.efficiency == pytest.approx(90.0) and g.comfort == pytest.approx(75.0)
    with pytest.raises(ValueError, match="comfort"):
        record(0, comfort=1.5)
    with pytest.raises(ValueError, match="efficiency_pct"):
        record(0, efficiency_pct=[-1.0])
