"""Scenarios: each type fires, and an agent that ignores it gets the matching infraction."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.actors.scenarios import SCENARIO_TYPES, validate_scenario
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.suites import RouteSuite, get_route, get_suite, register_suite

EXPECTED = {
    "S1": "collisions_layout",
    "S3": "collisions_pedestrian",
    "S4": "collisions_vehicle",  # a cyclist is a vehicle (LB1.0)
    "S7": "collisions_vehicle",
    "S8": "collisions_vehicle",
    "S9": "collisions_vehicle",
    "S10": "collisions_vehicle",
}


def single_scenario_suite():
    """One route per scenario type: the first town05-long-like route that has it, alone."""
    specs = {}
    for suite in ("town05-long-like", "town05-short-like"):
        for r in get_suite(suite).routes:
            for sc in r.scenarios:
                if sc["type"] not in specs:
                    specs[sc["type"]] = dataclasses.replace(
                        r, route_id=f"only-{sc['type']}", scenarios=(sc,)
                    )
    register_suite(
        RouteSuite("scenario-tests", "one scenario per route", tuple(specs.values())),
        overwrite=True,
    )
    return specs


@pytest.mark.parametrize("kind", SCENARIO_TYPES)
def test_scenario_fires_and_punishes_an_agent_that_ignores_it(kind):
    specs = single_scenario_suite()
    assert kind in specs, f"no evaluation route uses {kind}"
    env = gym.make(
        "PCSGUrban-v0",
        suite="scenario-tests",
        route=specs[kind].route_id,
        vehicle_density=0.0,
        pedestrian_density=0.0,
    ).unwrapped
    obs, _ = env.reset(seed=0)
    agent = RouteFollower(7.0)
    agent.bind(env)
    scenario = env.world.scenarios.scenarios[0]
    after = None
    for _ in range(6000):
        obs, _, term, trunc, _info = env.step(agent.act(obs))
        if scenario.fired and after is None:
            after = env.world.time
        if term or trunc or (after is not None and env.world.time > after + 25.0):
            break
    assert scenario.fired and scenario.actors, f"{kind} did not fire"
    counts = env.criteria.counts
    assert counts[EXPECTED[kind]] >= 1, f"{kind}: expected {EXPECTED[kind]}, got {counts}"
    others = {
        k
        for k in ("collisions_layout", "collisions_pedestrian", "collisions_vehicle")
        if k != EXPECTED[kind]
    }
    assert all(counts[k] == 0 for k in others)


def test_scenarios_trigger_on_position_not_time():
    specs = single_scenario_suite()
    env = gym.make(
        "PCSGUrban-v0",
        suite="scenario-tests",
        route=specs["S3"].route_id,
        vehicle_density=0.0,
        pedestrian_density=0.0,
    ).unwrapped
    env.reset(seed=0)
    for _ in range(600):  # a minute standing still: nothing happens
        env.step([0.0, 0.0, 1.0])
    assert not env.world.scenarios.scenarios[0].fired


def test_scenario_definitions_are_checked():
    route = get_route("town05-long-like", "town05-long-like/00")
    town = get_town("town05-like")
    with pytest.raises(ValueError, match="unknown scenario type"):
        validate_scenario({"type": "S99"}, route, town)
    with pytest.raises(ValueError, match="needs 'at'"):
        validate_scenario({"type": "S3"}, route, town)
    with pytest.raises(ValueError, match="needs 'junction'"):
        validate_scenario({"type": "S7", "junction": 99}, route, town)
    for suite in ("town05-long-like", "town05-short-like"):
        for r in get_suite(suite).routes:
            rt = get_route(suite, r.route_id)
            for sc in r.scenarios:
                validate_scenario(sc, rt, town)


def test_evaluation_suites_look_like_town05():
    long = get_suite("town05-long-like")
    lengths = [get_route(long, r).length for r in long.route_ids]
    assert len(lengths) == 10
    assert 500 <= min(lengths) <= 600 and 1900 <= max(lengths) <= 2150
    assert 11_500 <= sum(lengths) <= 13_000
    town = get_town("town05-like")
    controls = {
        town.junctions[j].control
        for r in long.route_ids
        for j, _a, _c in get_route(long, r).junctions
    }
    assert controls == {"signal", "all_way_stop", "two_way_stop", "priority", "priority_right"}
    kinds = {sc["type"] for r in long.routes for sc in r.scenarios}
    assert kinds == set(SCENARIO_TYPES)
    short = get_suite("town05-short-like")
    assert len(short) == 32
    assert all(90 <= get_route(short, r).length <= 600 for r in short.route_ids)


def _earliest_runner_routes():
    """Per S7-S10 type, the evaluation route whose runner junction comes first, alone."""
    best = {}
    for suite in ("town05-short-like", "town05-long-like"):
        for spec in get_suite(suite).routes:
            route = get_route(suite, spec.route_id)
            for sc in spec.scenarios:
                if sc["type"] not in ("S7", "S8", "S9", "S10"):
                    continue
                start = float(route.dense_s[route.junction_spans()[sc["junction"]][0]])
                if sc["type"] not in best or start < best[sc["type"]][0]:
                    best[sc["type"]] = (
                        start,
                        dataclasses.replace(spec, route_id=f"runner-{sc['type']}", scenarios=(sc,)),
                    )
    register_suite(
        RouteSuite("runner-tests", "one runner per route", tuple(s for _, s in best.values())),
        overwrite=True,
    )
    return {k: v for k, (_s, v) in best.items()}


@pytest.mark.parametrize("kind", ["S7", "S8", "S9", "S10"])
def test_a_runner_never_hits_a_driver_waiting_before_the_stop_line(kind):
    """Scenario actors are avoidable: stop 1 m before the line while the runner crosses."""
    spec = _earliest_runner_routes()[kind]
    env = gym.make(
        "PCSGUrban-v0",
        suite="runner-tests",
        route=spec.route_id,
        vehicle_density=0.0,
        pedestrian_density=0.0,
    ).unwrapped
    obs, _ = env.reset(seed=0)
    k = spec.scenarios[0]["junction"]
    line = float(env.route.dense_s[env.route.junction_spans()[k][0]])
    agent = RouteFollower(7.0, stop_at=line - 3.5)  # the front 1 m before the line
    agent.bind(env)
    scenario = env.world.scenarios.scenarios[0]
    fired_at, collisions, closest = None, [], float("inf")
    ego = env.world.ego
    for _ in range(4000):
        obs, _, _term, _trunc, info = env.step(agent.act(obs))
        collisions += [e for e in info["events"] if e["type"].startswith("collisions")]
        if scenario.fired and fired_at is None:
            fired_at = env.world.time
        for runner in scenario.actors:
            d = float(np.hypot(*(runner.position - ego.position)))
            closest = min(closest, d)
        if fired_at is not None and env.world.time > fired_at + 25.0:
            break
    assert fired_at is not None and scenario.actors, f"{kind} never released its runner"
    assert collisions == [], collisions
    # It really crossed the junction in front of the waiting ego.
    runner = scenario.actors[0]
    assert closest < 20.0 and (runner.junction_entry_time is not None or not runner.ignores_rules)
