"""Leaderboard 2.0's junction runners (``OppositeVehicleRunningRedLight``,
``OppositeVehicleTakingPriority``): released on LB2.0's 2.2 s trigger, they hit a driver that
ignores them, and an expert lets them pass. The lane obstacles are ``test_lane_obstacles.py``'s."""

import math
from dataclasses import replace

import gymnasium as gym
import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.routes import build_route
from pcsg_bench.envs.road.signals import GREEN, RED
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.envs.suites import RouteSuite, get_suite, register_suite
from pcsg_bench.expert.autopilot import Expert
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import (
    QUIET,
    approach_route,
    collisions,
    drive,
)

# (suite route, junction, side the adversary comes from): a signalised junction that route 03
# crosses straight, a priority-to-the-right junction that route 00 crosses straight.
RUNNERS = [
    ("OppositeVehicleRunningRedLight", "town05-long-like/03", 0, "right"),
    ("OppositeVehicleTakingPriority", "town05-long-like/00", 0, "right"),
]


def runner_env(name: str, route_id: str, k: int, direction: str):
    """A town05-long-like route with one runner 40 m before its junction ``k``, no background."""
    base = get_suite("town05-long-like").spec(route_id)
    town = get_town(base.town)
    route = build_route(town, base)
    at = float(route.dense_s[route.junction_spans()[k][0]]) - 40.0
    spec = replace(
        base,
        route_id=f"runner-{name}",
        scenarios=({"name": name, "at": max(at, 1.0), "direction": direction},),
    )
    register_suite(RouteSuite("runner-tests", "one runner", (spec,), background=QUIET), True)
    env = gym.make("PCSGUrban-v0", suite="runner-tests", route=0).unwrapped
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("name", "route_id", "k", "direction"), RUNNERS)
def test_a_junction_runner_hits_a_driver_that_ignores_it(name, route_id, k, direction):
    env = runner_env(name, route_id, k, direction)
    sc = env.world.scenarios.scenarios[0]
    events = drive(
        env,
        RouteFollower(7.0),
        until=lambda e: sc.triggered and e.world.time > sc.triggered_at + 25,
    )
    assert sc.released_at is not None
    assert "collisions_vehicle" in {e["type"] for e in collisions(events)}


@pytest.mark.parametrize(("name", "route_id", "k", "direction"), RUNNERS)
def test_a_junction_runner_is_released_2_2_s_before_the_ego_arrives(name, route_id, k, direction):
    env = runner_env(name, route_id, k, direction)
    sc = env.world.scenarios.scenarios[0]
    ego = env.world.ego
    drive(env, RouteFollower(7.0), until=lambda e: sc.released_at is not None)
    d = math.hypot(ego.position[0] - sc.collision[0], ego.position[1] - sc.collision[1])
    # Released the step it fell below 2.2 s (read one step later: less by up to ~0.25 s).
    assert 2.2 - 0.3 < d / ego.speed < 2.2
    assert sc.adversary.speed == pytest.approx(60 / 3.6)
    if name == "OppositeVehicleRunningRedLight":
        j, arm, _c = env.route.junctions[k]
        arms = env.world.town.junctions[j].arms
        states = {a: env.world.signals.state(j, a, env.world.time) for a in arms}
        assert states.pop(arm) == GREEN and set(states.values()) == {RED}  # frozen


@pytest.mark.parametrize(("name", "route_id", "k", "direction"), RUNNERS)
def test_the_expert_lets_the_runner_pass(name, route_id, k, direction):
    env = runner_env(name, route_id, k, direction)
    sc = env.world.scenarios.scenarios[0]
    events = drive(env, Expert(), until=lambda e: sc.done)
    assert sc.released_at is not None and sc.done and collisions(events) == []


def test_runner_definitions_are_checked():
    town = tiny_town("signal")
    route = approach_route(town)
    with pytest.raises(ValueError, match="'direction'"):
        build_scenario(
            {"name": "OppositeVehicleRunningRedLight", "at": 5.0, "direction": "up"}, route, town
        )
    with pytest.raises(ScenarioSetupError, match="unsignalised junction"):
        build_scenario({"name": "OppositeVehicleTakingPriority", "at": 5.0}, route, town)
    past = float(route.dense_s[route.junction_spans()[-1][1]]) + 1.0
    with pytest.raises(ScenarioSetupError, match="no junction ahead"):
        build_scenario({"name": "OppositeVehicleRunningRedLight", "at": past}, route, town)
