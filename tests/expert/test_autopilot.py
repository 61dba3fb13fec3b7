"""The expert drives the smoke and training routes almost perfectly; its switches work."""

import gymnasium as gym
import numpy as np

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.road.signals import RED
from pcsg_bench.envs.suites import get_suite
from pcsg_bench.expert.autopilot import Expert, ExpertConfig, no_rules_expert
from pcsg_bench.rollout import run_episode
from tests.conftest import force_signal


def drive_suite(suite: str, route_ids, agent_factory):
    env = gym.make("PCSGUrban-v0", suite=suite)
    results = [
        run_episode(env, agent_factory(), seed=k, route=rid) for k, rid in enumerate(route_ids)
    ]
    env.close()
    return results


def test_expert_on_smoke_and_20_training_routes(capsys):
    results = drive_suite("smoke", get_suite("smoke").route_ids, Expert)
    results += drive_suite("training", get_suite("training").route_ids[:20], Expert)
    completed = sum(r.summary["status"] == "Completed" for r in results)
    totals = {}
    for r in results:
        for k, v in r.summary["infractions"].items():
            totals[k] = totals.get(k, 0) + v
    collisions = (
        totals["collisions_pedestrian"] + totals["collisions_vehicle"] + totals["collisions_layout"]
    )
    with capsys.disabled():
        print(f"\nexpert: {completed}/{len(results)} routes completed, infractions {totals}")
    assert completed >= 0.95 * len(results)
    assert totals["red_light"] == 0 and totals["stop_infraction"] == 0
    assert collisions <= 1
    assert all(r.error is None for r in results)


def test_expert_stops_for_red_and_reports_the_hazard():
    env = gym.make(
        "PCSGUrban-v0",
        suite="smoke",
        route="smoke/signal-left",
        vehicle_density=0.0,
        pedestrian_density=0.0,
    ).unwrapped
    obs, _ = env.reset(seed=0)
    j, arm, _ = env.route.junctions[0]
    force_signal(env.world, j, arm, RED, hold=30.0)
    expert = Expert()
    expert.bind(env)
    expert.reset(env.route.public_info())
    waited = False
    for _ in range(250):
        obs, *_ = env.step(expert.act(obs))
        if env.world.ego.speed < 0.05 and env.world.time > 10.0:
            waited = True
            assert expert.hazards[2] == 1  # red-light hazard flag
            stop = env.world.upcoming_stop(30.0)
            assert stop is not None and 0.0 <= stop[2] <= 3.0  # stopped just before the line
            break
    assert waited
    assert env.criteria.counts["red_light"] == 0


def test_no_rules_runs_lights_and_stops():
    results = drive_suite("smoke", get_suite("smoke").route_ids, no_rules_expert)
    stop = sum(r.summary["infractions"]["stop_infraction"] for r in results)
    assert stop >= 1
    assert no_rules_expert().config.obey_lights is False


def test_violation_rate_makes_an_imperfect_expert():
    env = gym.make(
        "PCSGUrban-v0",
        suite="smoke",
        route="smoke/stop-right",
        vehicle_density=0.0,
        pedestrian_density=0.0,
    )
    good = run_episode(env, Expert(), seed=0)
    bad = run_episode(env, Expert(violation_rate=1.0), seed=0)
    assert good.summary["infractions"]["stop_infraction"] == 0
    assert bad.summary["infractions"]["stop_infraction"] == 1


def test_config_validation():
    import pytest

    with pytest.raises(ValueError, match="violation_rate"):
        ExpertConfig(violation_rate=2.0)
    assert np.isclose(Expert(cruise_speed=5.0).config.cruise_speed, 5.0)


def test_expert_on_a_generated_town_it_never_saw(tmp_path):
    """Held out for real: a town from random parameters, routes and scenarios attached as for
    town05-long-like (``pcsg-bench suite generate``)."""
    from pcsg_bench.envs.suites.files import save_suite
    from pcsg_bench.envs.suites.generation import generate_suite

    path = save_suite(tmp_path / "held-out.json", generate_suite(4242, 3, (300.0, 500.0)))
    suite = get_suite(str(path))
    assert any(spec.scenarios for spec in suite.routes)
    results = drive_suite(str(path), suite.route_ids, Expert)
    totals = {
        k: sum(r.summary["infractions"][k] for r in results)
        for k in results[0].summary["infractions"]
    }
    assert all(r.summary["status"] == "Completed" for r in results), totals
    assert totals["red_light"] == 0 and totals["stop_infraction"] == 0
    assert totals["collisions_vehicle"] + totals["collisions_pedestrian"] == 0


def test_expert_pids_are_the_agents_pid_with_the_python_mean():
    from pcsg_bench.agents.controller import PIDController

    env = gym.make("PCSGUrban-v0", suite="smoke")
    env.reset(seed=0)
    expert = Expert()
    expert.bind(env.unwrapped)
    env.close()
    assert isinstance(expert._turn, PIDController) and expert._turn.python_mean
    assert isinstance(expert._speed, PIDController) and expert._speed.python_mean
    # The two means differ in the last bits on some windows; the expert keeps Python's sum.
    errors = [float(e) for e in np.random.default_rng(6).normal(size=20)]
    pid = PIDController(0.0, 1.0, 0.0, n=20, python_mean=True)
    for e in errors:
        pid.step(e)
    assert pid.integral == sum(errors) / 20


def test_a_standing_expert_with_its_tail_before_the_line_waits_for_green():
    """LB1.0's red-light test checks the tail: standing astride the line at red, the expert
    waits for green instead of driving its tail over the line."""
    from pcsg_bench.agents.route_follower import RouteFollower
    from pcsg_bench.envs.road.signals import GREEN

    env = gym.make(
        "PCSGUrban-v0",
        suite="smoke",
        route="smoke/signal-left",
        vehicle_density=0.0,
        pedestrian_density=0.0,
    ).unwrapped
    obs, _ = env.reset(seed=0)
    j, arm, _ = env.route.junctions[0]
    route, ego = env.route, env.world.ego
    line = float(route.dense_s[route.junction_spans()[0][0]])
    sig = env.world.signals
    sig.override(j, {arm: GREEN}, env.world.time)
    # Drive up and stand with the front about 1 m past the stop line (the tail 4 m before it).
    follower = RouteFollower(3.0, stop_at=line + 1.0 - 0.5 * ego.LENGTH)
    follower.bind(env)
    for _ in range(600):
        obs, *_ = env.step(follower.act(obs))
        if env.world.time > 5.0 and ego.speed < 0.01:
            break
    sig.override(j, {arm: RED}, env.world.time)
    expert = Expert()
    expert.bind(env)
    expert.reset(route.public_info())
    for _ in range(30):
        obs, *_ = env.step(expert.act(obs))
    assert ego.speed < 0.05 and expert.reason in ("red_light", "yellow_light")
    sig.override(j, {arm: GREEN}, env.world.time)
    for _ in range(30):
        obs, _r, _te, _tr, info = env.step(expert.act(obs))
        assert not [e for e in info["events"] if e["type"] == "red_light"]
    assert ego.speed > 0.5  # it goes on green
