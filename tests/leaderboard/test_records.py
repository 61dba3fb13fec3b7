"""Tests of route records (pcsg_bench.leaderboard.records): building, statuses, JSON, checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcsg_bench.core.events import (
    blocked_message,
    collision_message,
    make_event,
    outside_lanes_message,
    red_light_message,
)
from pcsg_bench.leaderboard import metrics as m
from pcsg_bench.leaderboard.records import InconsistentScoresError, RouteRecord, make_route_record
from tests.leaderboard.sample_records import VEH, record


def test_numpy_inputs_are_converted_to_json_types():
    # The event side of the conversion is tested in tests/core/test_events.py.
    other = {"id": np.int64(7), "type": "vehicle.car"}
    e = make_event("collisions_vehicle", np.float32(2.5), np.array([1.25, -3.5], np.float32), other)
    r = make_route_record(
        index=np.int64(4),
        route_id="r",
        seed=np.int32(1),
        suite="mini",
        agent="agent_a",
        route_length_m=np.float32(800.0),
        route_completion_pct=np.float64(50.0),
        route_completion_m=np.float32(400.0),
        completed=False,
        outside_route_lanes_pct=0.0,
        outside_route_lanes_m=0.0,
        events=[e],
        duration_game=np.float32(30.0),
        duration_system=1.0,
    )
    assert (type(r.index), type(r.seed)) == (int, int)
    assert RouteRecord.from_json(json.loads(json.dumps(r.to_json()))) == r


def test_make_route_record_scores_and_infraction_lists():
    events = [
        make_event("red_light", 20.0, (5.0, 6.0), {"id": 3, "type": "traffic.traffic_light"}),
        make_event("collisions_vehicle", 10.0, (1.0, 2.0), VEH),
        make_event("outside_route_lanes", 12.0, (3.0, 3.0)),
        make_event(
            "collisions_pedestrian", 30.0, (7.0, 8.0), {"id": 4, "type": "walker.pedestrian"}
        ),
    ]
    r = record(0, rc=60.0, completed=False, events=events, offroad_m=30.0, offroad_pct=5.0)
    assert [e.time for e in r.events] == [10.0, 12.0, 20.0, 30.0]
    assert r.infraction_counts == {
        "collisions_pedestrian": 1,
        "collisions_vehicle": 1,
        "collisions_layout": 0,
        "red_light": 1,
        "stop_infraction": 0,
        "outside_route_lanes": 1,
        "route_dev": 0,
        "route_timeout": 0,
        "vehicle_blocked": 0,
    }
    assert r.infractions["outside_route_lanes"] == (
        "Agent went outside its route lanes for about 30.0 meters (5.0% of the completed route)",
    )
    assert r.offroad_m == 30.0
    assert r.scores.score_route == 60.0
    assert r.scores.score_penalty == pytest.approx(0.6 * 0.7 * 0.5 * 0.95)
    assert r.scores.score_composed == pytest.approx(60.0 * 0.6 * 0.7 * 0.5 * 0.95)
    assert r.status == m.STATUS_FAILED
    with pytest.raises(ValueError, match="both be zero or both positive"):
        record(1, rc=60.0, completed=False, offroad_m=10.0, offroad_pct=0.0)


@pytest.mark.parametrize(
    ("kind", "status"),
    [
        ("route_dev", "Failed - Agent deviated from the route"),
        ("vehicle_blocked", "Failed - Agent got blocked"),
        ("route_timeout", "Failed - Agent timed out"),
    ],
)
def test_route_ending_statuses(kind, status):
    r = record(0, rc=35.0, completed=False, events=[make_event(kind, 99.0, (4.0, 5.0))])
    assert r.status == status
    assert r.scores.score_penalty == 1.0  # no factor for route-ending infractions
    assert r.infraction_counts[kind] == 1


def test_status_precedence_and_crash():
    crashed = record(0, rc=12.0, completed=False, error="ZeroDivisionError: division by zero")
    assert crashed.status == "Failed - Agent crashed"
    assert crashed.error == "ZeroDivisionError: division by zero"
    # LB1.0 overwrites the crash reason by timeout, then deviation, then block.
    both = [make_event("route_timeout", 9.0, (0, 0)), make_event("route_dev", 9.0, (0, 0))]
    assert record(1, rc=12.0, completed=False, events=both, error="x").status == (
        "Failed - Agent deviated from the route"
    )
    assert record(2).status == "Completed"


def test_record_json_round_trip_is_exact():
    events = [make_event("collisions_layout", 1.5, (0.1, 0.2), {"id": 9, "type": "static.prop"})]
    r = record(3, seed=2, rc=77.7, completed=False, events=events, offroad_m=1.5, offroad_pct=0.3)
    again = RouteRecord.from_json(json.loads(json.dumps(r.to_json())))
    assert again == r
    assert again.to_json() == r.to_json()


def test_plain_lb10_record_is_accepted():
    lb = {
        "index": 0,
        "route_id": "RouteScenario_0",
        "status": "Failed - Agent got blocked",
        "infractions": {
            "collisions_layout": [],
            "collisions_pedestrian": [],
            "collisions_vehicle": [collision_message("vehicle.audi.tt", 5, 1, 2)],
            "outside_route_lanes": [outside_lanes_message(20.0, 4.0)],
            "red_light": [],
            "route_dev": [],
            "route_timeout": [],
            "stop_infraction": [],
            "vehicle_blocked": [blocked_message(3, 4)],
        },
        "meta": {"duration_game": 10.0, "duration_system": 20.0, "route_length": 500.0},
        "scores": {"score_composed": 28.8, "score_penalty": 0.576, "score_route": 50},
    }
    r = RouteRecord.from_json(lb)
    assert (r.seed, r.suite, r.agent, r.events, r.error) == (0, "", "", (), None)
    assert r.route_completion_m == 250.0
    assert r.outside_route_lanes_pct == 4.0
    assert r.offroad_m == 20.0
    bad = json.loads(json.dumps(lb))
    del bad["infractions"]["vehicle_blocked"]
    with pytest.raises(ValueError, match=r"missing \['vehicle_blocked'\]"):
        RouteRecord.from_json(bad)
    bad = json.loads(json.dumps(lb))
    bad["scores"]["score_composed"] = 30.0
    with pytest.raises(ValueError, match="score_composed"):
        RouteRecord.from_json(bad)
    bad = json.loads(json.dumps(lb))
    bad["status"] = "Crashed somehow"
    with pytest.raises(ValueError, match=r"LB1\.0 status"):
        RouteRecord.from_json(bad)


def lb10_offroad_record(score_penalty: float) -> dict:
    """A plain LB1.0 record: LB1.0 scores with the exact off-road % but writes it rounded."""
    exact_pct = 17.2711
    return {
        "index": 0,
        "route_id": "RouteScenario_3",
        "status": "Completed",
        "infractions": {
            **{k: [] for k in m.INFRACTION_KEYS},
            "red_light": [red_light_message(971, 341.25, 209.1, 0.104)],
            "outside_route_lanes": [outside_lanes_message(9.0, exact_pct)],
        },
        "meta": {"duration_game": 60.0, "duration_system": 70.0, "route_length": 52.1},
        "scores": {
            "score_composed": 100.0 * score_penalty,
            "score_penalty": score_penalty,
            "score_route": 100.0,
        },
    }


def test_consistent_plain_lb10_record_with_rounded_offroad_pct_loads():
    exact = 0.7 * (1 - 17.2711 / 100)
    r = RouteRecord.from_json(lb10_offroad_record(exact))
    assert r.outside_route_lanes_pct == 17.27  # what the message says
    assert r.scores.score_penalty == exact
    with pytest.raises(
        InconsistentScoresError,
        match=r"record 0 \(route 'RouteScenario_3', seed 0\): score_penalty 0\.7 does not match "
        r"its infractions \(expected 0\.57911 ± 3\.5e-05, its off-road % being rounded\)",
    ):
        RouteRecord.from_json(lb10_offroad_record(0.7))
