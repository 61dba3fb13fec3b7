"""The junction runners of leaderboard 2.0 (benchmark v2's S7-S9, S10): each fires on position
and punishes a driver that ignores it, and its actors are avoidable. The lane obstacles are
``test_lane_obstacles.py``'s."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.scenarios import build_scenario
from pcsg_bench.envs.suites import RouteSuite, get_suite, register_suite
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import (
    QUIET,
    approach_route,
    collisions,
    drive,
)

# Benchmark v2's town05-long-like/00 and where it had its runners: an S10 at junction 2 (a
# priority junction) and an S7 at junction 3 (signalised).
RUNNERS = [
    ("OppositeVehicleRunningRedLight", {"junction": 3, "movement": "straight"}),
    ("OppositeVehicleTakingPriority", {"junction": 2}),
]


def runner_env(name: str, extra: dict):
    """town05-long-like/00 with one runner, no background."""
    base = get_suite("town05-long-like").spec("town05-long-like/00")
    spec = replace(base, route_id=f"runner-{name}", scenarios=({"name": name, **extra},))
    register_suite(RouteSuite("runner-tests", "one runner", (spec,), background=QUIET), True)
    env = gym.make("PCSGUrban-v0", suite="runner-tests", route=0).unwrapped
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("name", "extra"), RUNNERS)
def test_a_junction_runner_hits_a_driver_that_ignores_it(name, extra):
    env = runner_env(name, extra)
    sc = env.world.scenarios.scenarios[0]
    events = drive(
        env,
        RouteFollower(7.0),
        until=lambda e: sc.triggered and e.world.time > sc.triggered_at + 25,
    )
    assert sc.triggered and sc.actors
    assert "collisions_vehicle" in {e["type"] for e in collisions(events)}


@pytest.mark.parametrize(("name", "extra"), RUNNERS)
def test_a_junction_runner_never_hits_a_driver_waiting_before_the_line(name, extra):
    env = runner_env(name, extra)
    sc = env.world.scenarios.scenarios[0]
    line = float(env.route.dense_s[env.route.junction_spans()[extra["junction"]][0]])
    ego = env.world.ego
    closest = []
    events = drive(
        env,
        RouteFollower(7.0, stop_at=line - 3.5),  # the front 1 m before the line
        until=lambda e: sc.triggered and e.world.time > sc.triggered_at + 25,
        on_step=lambda e: closest.append(
            min((float(np.hypot(*(a.position - ego.position))) for a in sc.actors), default=99.0)
        ),
    )
    assert sc.triggered and sc.actors and collisions(events) == []
    assert min(closest) < 20.0  # it really crossed in front of the waiting ego


def test_runner_definitions_are_checked():
    town = tiny_town("signal")
    route = approach_route(town)
    with pytest.raises(ValueError, match="movement"):
        build_scenario({"name": "OppositeVehicleRunningRedLight", "junction": 0}, route, town)
    with pytest.raises(ValueError, match="unsignalised junction"):
        build_scenario({"name": "OppositeVehicleTakingPriority", "junction": 0}, route, town)
    with pytest.raises(ValueError, match="'junction'"):
        build_scenario(
            {"name": "OppositeVehicleRunningRedLight", "junction": 5, "movement": "left"},
            route,
            town,
        )
