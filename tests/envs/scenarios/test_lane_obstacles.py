"""Leaderboard 2.0's lane obstacles (``Accident``, ``ConstructionObstacle``, ``ParkedObstacle``):
their props where scenario_runner puts them, an expert that passes them, and the 240 s scenario
timeout for an ego that does not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcsg_bench.envs.criteria import CriteriaConfig
from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.envs.scenarios.base import Scenario
from pcsg_bench.expert.autopilot import Expert
from pcsg_bench.leaderboard.records import record_from_episode
from pcsg_bench.rollout import EpisodeResult
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, collisions, drive, scenario_env

CLASSES = ("ParkedObstacle", "Accident", "ConstructionObstacle")
# The two-lane tiny town's approach runs north on the lane next to the centre line (x = 101.75),
# so the way round is the kerb lane on its right: the obstacles lean left ("direction": "left").
LANE_X = 101.75
LEFT = {"at": 5.0, "distance": 30.0, "direction": "left"}


def _env(name: str, **kw):
    return scenario_env([{"name": name, **LEFT}], two_lane=True, **kw)


def _props(env) -> list[tuple[str, float, float]]:
    """(label, metres left of the lane centre, route metres) of every prop, sorted by s."""
    route = env.route
    out = []
    for ob in [*env.world.obstacles, *env.world.flat_props]:
        x, y = float(ob.position[0]), float(ob.position[1])
        s = float(y - route.dense[0][1] + route.dense_s[0])  # the route runs north from x = 101.75
        out.append((getattr(ob, "label", "debris"), round(LANE_X - x, 2), round(s, 2)))
    return sorted(out, key=lambda p: (p[2], p[1]))


def test_props_stand_where_scenario_runner_puts_them():
    width = 3.5
    parked = _props(_env("ParkedObstacle"))
    assert parked == [("parked_car", round(0.7 * width / 2, 2), 35.0)]
    accident = _props(_env("Accident"))
    assert [(p[0], p[2]) for p in accident] == [
        ("police_car", 35.0),
        ("crashed_car", 45.0),
        ("crashed_car", 51.0),
    ]
    assert {p[1] for p in accident} == {round(0.6 * width / 2, 2)}
    site = _props(_env("ConstructionObstacle"))
    assert site[0] == ("traffic_warning", 0.0, 30.0)  # 5 m before, across the lane centre
    cones = [p for p in site if p[0] == "cone"]
    edge = round(-0.85 * width / 2, 2)  # on the far side from "direction": the right
    along = [(edge, s) for s in (37.0, 39.0, 41.0, 43.0)]  # every 2 m after the point
    assert [(c[1], c[2]) for c in cones[:4]] == along
    assert [c[1] for c in cones if c[2] == 43.0] == [edge, edge + 1, edge + 2, edge + 3]


def test_a_walk_to_the_obstacle_stops_before_the_junction():
    town = tiny_town("signal", two_lane=True)
    route = approach_route(town)
    junction = float(route.dense_s[route.junction_spans()[0][0]])
    sc = build_scenario({"name": "Accident", **LEFT, "distance": 500.0}, route, town)
    assert sc.obstacle_s + 16.0 <= junction  # the last crashed car still before the junction
    assert sc.obstacle_s + 16.0 == pytest.approx(junction, abs=1.0)


def test_an_obstacle_needs_a_lane_of_its_own_direction_to_pass_by():
    one_lane = tiny_town("signal")
    with pytest.raises(ScenarioSetupError, match="TwoWays"):
        build_scenario({"name": "ParkedObstacle", "at": 5.0}, approach_route(one_lane), one_lane)
    two_lane = tiny_town("signal", two_lane=True)
    route = approach_route(two_lane)  # the lane next to the centre line: no lane on its left
    with pytest.raises(ScenarioSetupError, match="left of the route's lane"):
        build_scenario({"name": "Accident", "at": 5.0, "direction": "right"}, route, two_lane)
    with pytest.raises(ValueError, match="'direction'"):
        build_scenario({"name": "Accident", "at": 5.0, "direction": "up"}, route, two_lane)


@pytest.mark.parametrize("name", CLASSES)
def test_the_expert_passes_it_and_it_ends_past_the_props(name):
    env = _env(name)
    sc = env.world.scenarios.scenarios[0]
    events = drive(env, Expert(), steps=1500)
    assert collisions(events) == [] and env.criteria.status == "Completed"
    assert sc.done and not any(e["type"] == "scenario_timeouts" for e in events)
    assert env.world.obstacles == [] and env.world.flat_props == []  # ActorDestroy at the end


@pytest.mark.parametrize("name", CLASSES)
def test_a_blind_driver_hits_it(name):
    env = _env(name)
    events = drive(env, steps=600)  # the rule-blind route follower
    assert "collisions_layout" in {e["type"] for e in collisions(events)}


def _stand(env, seconds: float) -> list[dict]:
    """Drive to 10 m before the props with the expert, then stand there for ``seconds``."""
    sc: Scenario = env.world.scenarios.scenarios[0]
    events = drive(env, Expert(), until=lambda e: e.world.scenarios.progress.s > sc.first_s - 12)
    assert sc.triggered and not sc.done
    t_end = env.world.time + seconds
    while env.world.time < t_end and not env.criteria.done:
        events += env.step(np.array([0.0, 0.0, 1.0]))[4]["events"]
    return events


def test_it_times_out_240_s_after_its_trigger_and_the_ego_was_not_blocked_meanwhile():
    long_route = CriteriaConfig(timeout_extra=2000.0)  # LB1.0's 0.8 s/m would end it first
    env = _env("ParkedObstacle", criteria=long_route)
    sc = env.world.scenarios.scenarios[0]
    events = _stand(env, 250.0)
    timeouts = [e for e in events if e["type"] == "scenario_timeouts"]
    assert len(timeouts) == 1 and timeouts[0]["message"] == "Agent timed out a scenario"
    assert timeouts[0]["time"] == pytest.approx(sc.triggered_at + 240.0, abs=0.15)
    assert sc.done and env.world.obstacles == []  # removed: the way is free again
    assert "vehicle_blocked" not in {e["type"] for e in events}  # the test was off meanwhile
    assert env.criteria.blocked_for < 15.0  # and restarted at the timeout
    assert "scenario_timeouts" not in env.criteria.summary()["infractions"]


def test_a_timeout_costs_lb2_points_only():
    env = _env("ConstructionObstacle", criteria=CriteriaConfig(timeout_extra=2000.0))
    _stand(env, 245.0)
    drive(env, Expert(), steps=600)
    summary = env.criteria.summary()
    result = EpisodeResult(
        "r", 0, summary, events=list(env.criteria.events), duration_game=env.world.time
    )
    record = record_from_episode(result, index=0, seed=0, suite="s", agent="a")
    assert record.scores.score_penalty == 1.0
    factor = math.prod(1 - 0.3 * (1 - v / 100) for v in summary["min_speed_pct"] if v < 100)
    assert record.scores_lb2.score_penalty == pytest.approx(0.7 * factor)
    assert len(record.infractions_lb2["scenario_timeouts"]) == 1
