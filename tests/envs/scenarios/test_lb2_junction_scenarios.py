"""Leaderboard 2.0's ``BlockedIntersection`` and ``PedestrianCrossing`` on the tiny town's centre
junction: where their actors stand and when they act, an expert that waits for them and a blind
driver that hits them."""

from __future__ import annotations

import itertools
import math

import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.signals import GREEN, RED
from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.expert.autopilot import Expert
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, collisions, drive, scenario_env

# The approach runs north on x = 101.75 to the centre junction's stop line.
LANE_X = 101.75


def test_the_blocker_appears_at_the_trigger_5_m_past_the_junction():
    env = scenario_env([{"name": "BlockedIntersection", "at": 20.0}])
    sc = env.world.scenarios.scenarios[0]
    exit_s = float(env.route.dense_s[env.route.junction_spans()[0][1] + 1])
    assert sc.blocker_s == pytest.approx(exit_s + 5.0)
    assert env.world.obstacles == []  # hidden until the trigger
    drive(env, Expert(), until=lambda e: sc.triggered)
    assert [ob.label for ob in env.world.obstacles] == ["blocking_car"]


def test_the_expert_waits_behind_the_blocker_until_it_goes():
    env = scenario_env([{"name": "BlockedIntersection", "at": 5.0}])
    sc = env.world.scenarios.scenarios[0]
    stood = []
    events = drive(env, Expert(), on_step=lambda e: stood.append(e.world.ego.speed < 0.1))
    assert collisions(events) == [] and env.criteria.status == "Completed"
    assert sc.done and env.world.obstacles == []
    assert sum(stood) * env.world.dt > 5.0  # it stood behind it for most of its 10 s
    assert "scenario_timeouts" not in {e["type"] for e in events}


def test_a_blind_driver_hits_the_blocker():
    env = scenario_env([{"name": "BlockedIntersection", "at": 5.0}])
    events = drive(env, RouteFollower(6.0))
    assert "collisions_layout" in {e["type"] for e in collisions(events)}


def test_three_walkers_appear_on_the_kerb_and_cross_when_the_ego_is_near():
    env = scenario_env([{"name": "PedestrianCrossing", "at": 5.0}])
    sc = env.world.scenarios.scenarios[0]
    kerb = LANE_X + 1.75  # one lane, no parking strip
    assert sorted(round(x - kerb, 2) for x, _y, _h in sc.places) == [0.5, 1.5, 2.5]
    drive(env, RouteFollower(4.0), until=lambda e: sc.triggered)
    assert len(env.world.pedestrians.peds) == 3 and sc.released_at is None
    ego = env.world.ego
    drive(env, RouteFollower(4.0), until=lambda e: sc.released_at is not None)
    d = math.hypot(ego.position[0] - sc.collision[0], ego.position[1] - sc.collision[1])
    assert d < 12.0 + 0.5 or d / ego.speed < 3.5 + 0.15  # released on LB2.0's condition


def test_the_expert_yields_to_the_walkers_and_a_blind_driver_hits_one():
    env = scenario_env([{"name": "PedestrianCrossing", "at": 5.0}])
    sc = env.world.scenarios.scenarios[0]
    events = drive(env, Expert())
    assert collisions(events) == [] and env.criteria.status == "Completed"
    assert sc.done and env.world.pedestrians.peds == []  # gone once they have crossed
    env = scenario_env([{"name": "PedestrianCrossing", "at": 5.0}])
    events = drive(env, RouteFollower(6.0))
    assert "collisions_pedestrian" in {e["type"] for e in collisions(events)}


@pytest.mark.parametrize("name", ["BlockedIntersection", "PedestrianCrossing"])
def test_they_need_a_junction_ahead(name):
    town = tiny_town("signal")
    route = approach_route(town)
    past = float(route.dense_s[route.junction_spans()[-1][1]]) + 1.0
    with pytest.raises(ScenarioSetupError, match="no junction ahead"):
        build_scenario({"name": name, "at": past}, route, town)


def test_priority_at_junction_holds_the_ego_green_until_it_has_left_the_junction():
    env = scenario_env([{"name": "PriorityAtJunction", "at": 5.0}])
    sc = env.world.scenarios.scenarios[0]
    signals, j, arm = env.world.signals, sc.junction, sc.arm
    drive(env, RouteFollower(6.0), until=lambda e: sc.triggered)
    seen = []

    def states(e):
        t = e.world.time
        seen.append({a: signals.state(j, a, t) for a in e.world.town.junctions[j].arms})

    events = drive(env, RouteFollower(6.0), until=lambda e: sc.done, on_step=states)
    assert all(s.pop(arm) == GREEN and set(s.values()) == {RED} for s in seen[:-1])
    assert "red_light" not in {e["type"] for e in events}  # a rule-blind driver gets through
    assert not signals.overridden(j)  # its cycle again once the ego is out


def test_priority_at_junction_needs_traffic_lights():
    town = tiny_town("all_way_stop")
    with pytest.raises(ScenarioSetupError, match="no traffic lights"):
        build_scenario({"name": "PriorityAtJunction", "at": 5.0}, approach_route(town), town)


FLOW = {"flow_speed": 10.0, "source_dist_interval": [30.0, 60.0]}


def test_a_flow_runs_from_its_source_to_its_sink_at_its_speed_and_spacing():
    env = scenario_env([{"name": "SignalizedJunctionLeftTurn", "at": 5.0, **FLOW}], turns="L")
    sc = env.world.scenarios.scenarios[0]
    drive(env, RouteFollower(4.0, stop_at=40.0), until=lambda e: sc.triggered)
    assert sc.source_s == pytest.approx(max(0.0, env.world.town.table.length[sc.entry] - 40.0))
    traffic = env.world.traffic
    spacing = []

    def watch(e):
        on = sorted(v.s for v in traffic.vehicles if v.lane_uid == sc.entry)
        spacing.extend(b - a for a, b in itertools.pairwise(on))
        for v in traffic.vehicles:
            assert v.speed == pytest.approx(10.0)  # exactly the flow's speed
            assert not (v.lane_uid == sc.exit and v.s > sc.sink_s + 1.1)  # removed at the sink

    drive(env, RouteFollower(4.0, stop_at=40.0), steps=400, on_step=watch)
    cars = [v for v in sc.actors]
    assert len(cars) >= 5 and all(v not in traffic.vehicles or v.ignores_rules for v in cars)
    assert spacing and 30.0 - 1.1 <= min(spacing) and max(spacing) <= 60.0 + 1.1


def test_the_lights_hold_the_ego_red_for_5_s_with_the_flow_green_then_both_green():
    env = scenario_env([{"name": "SignalizedJunctionLeftTurn", "at": 5.0, **FLOW}], turns="L")
    sc = env.world.scenarios.scenarios[0]
    signals = env.world.signals
    drive(env, RouteFollower(4.0, stop_at=40.0), until=lambda e: sc.triggered)
    t0 = sc.triggered_at

    def states():
        t = env.world.time
        return signals.state(sc.junction, sc.arm, t), signals.state(sc.junction, sc.source_arm, t)

    assert states() == (RED, GREEN)
    drive(env, RouteFollower(4.0, stop_at=40.0), until=lambda e: e.world.time > t0 + 4.7)
    assert states() == (RED, GREEN)
    drive(env, RouteFollower(4.0, stop_at=40.0), until=lambda e: e.world.time > t0 + 5.3)
    assert states() == (GREEN, GREEN)


@pytest.mark.parametrize("signalized", [True, False])
def test_the_expert_merges_into_the_flow_turning_right_and_a_blind_driver_is_hit(signalized):
    name = "SignalizedJunctionRightTurn" if signalized else "NonSignalizedJunctionRightTurn"
    control = "signal" if signalized else "priority"
    spec = [{"name": name, "at": 5.0, **FLOW}]
    env = scenario_env(spec, turns="R", control=control)
    sc = env.world.scenarios.scenarios[0]
    events = drive(env, Expert())
    assert collisions(events) == [] and env.criteria.status == "Completed" and sc.done
    assert env.world.traffic.vehicles == []  # the flow removed with the scenario
    hit = False
    for seed in range(3):  # a gap can let a blind driver through: one hit in three tries
        env = scenario_env(spec, turns="R", control=control, seed=seed)
        hit |= bool(collisions(drive(env, RouteFollower(6.0), steps=600)))
    assert hit


def test_a_turn_scenario_needs_the_route_to_turn_that_way_at_the_right_junction():
    town = tiny_town("signal")
    with pytest.raises(ScenarioSetupError, match="does not turn left"):
        build_scenario(
            {"name": "SignalizedJunctionLeftTurn", "at": 5.0}, approach_route(town, "S"), town
        )
    with pytest.raises(ScenarioSetupError, match="unsignalised junction"):
        build_scenario(
            {"name": "NonSignalizedJunctionLeftTurn", "at": 5.0}, approach_route(town, "L"), town
        )
    with pytest.raises(ValueError, match="source_dist_interval"):
        build_scenario(
            {"name": "SignalizedJunctionLeftTurn", "at": 5.0, "source_dist_interval": [5, 1]},
            approach_route(town, "L"),
            town,
        )
