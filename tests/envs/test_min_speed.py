"""LB2.0's minimum-speed criterion and Bench2Drive's efficiency (scenario_runner
``MinimumSpeedRouteTest``): known answers on a scripted ego and traffic, and what an env run
reports of them."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.actors.base import ActorKind
from pcsg_bench.envs.min_speed import MinSpeedConfig, MinSpeedTest, surrounding_traffic_speed
from pcsg_bench.expert.autopilot import Expert
from pcsg_bench.leaderboard.records import record_from_episode
from pcsg_bench.rollout import run_episode


def _car(x: float, speed: float, kind: str = ActorKind.CAR) -> SimpleNamespace:
    return SimpleNamespace(kind=kind, position=np.array([x, 0.0]), speed=speed)


def _world(cars: list) -> SimpleNamespace:
    ego = SimpleNamespace(position=np.array([0.0, 0.0]), speed=0.0)
    return SimpleNamespace(
        ego=ego, traffic=SimpleNamespace(vehicles=cars), scenarios=None, time=0.0
    )


CONFIG = MinSpeedConfig()


def _drive(test: MinSpeedTest, world, start: float, end: float, speed: float) -> list[float]:
    """The ego at ``speed`` from route metre ``start`` to ``end``, 1 m per step."""
    world.ego.speed = speed
    scored = []
    for s in np.arange(start, end, 1.0):
        scored += test.update(float(s), speed, surrounding_traffic_speed(world, CONFIG))
    return scored


def test_each_quarter_is_scored_against_the_traffic_around_the_ego():
    # Two cars near the ego (mean 10 m/s); a standing car beyond the 45 m radius and a cyclist
    # near it do not count.
    cars = [_car(10.0, 8.0), _car(-20.0, 12.0), _car(300.0, 0.0), _car(5.0, 1.0, ActorKind.CYCLIST)]
    world = _world(cars)
    test = MinSpeedTest(400.0, 4, CONFIG)
    scored = _drive(test, world, 0.0, 101.0, speed=5.0)  # quarter 1 at half the traffic's speed
    scored += _drive(test, world, 101.0, 202.0, speed=10.0)  # quarter 2 at its speed
    world.traffic.vehicles = []
    scored += _drive(test, world, 202.0, 303.0, speed=1.0)  # quarter 3 with no traffic
    world.traffic.vehicles = cars
    scored += _drive(test, world, 303.0, 390.0, speed=7.5)  # the last one, ended at 97.5 %
    assert scored == [50.0, 100.0, 100.0]
    assert test.finish(390.0) == [75.0] and test.values == [50.0, 100.0, 100.0, 75.0]


def test_a_route_ended_early_drops_the_segment_in_progress():
    world = _world([_car(10.0, 10.0)])
    test = MinSpeedTest(400.0, 4, CONFIG)
    _drive(test, world, 0.0, 150.0, speed=2.0)
    assert test.finish(150.0) == [] and test.values == [20.0]


def test_the_radius_grows_with_the_ego_speed():
    world = _world([_car(60.0, 10.0)])  # 60 m away: inside 45 + 1.7 × 10 m only
    world.ego.speed = 5.0
    assert surrounding_traffic_speed(world, CONFIG) is None
    world.ego.speed = 10.0
    assert surrounding_traffic_speed(world, CONFIG) == 10.0


def test_config_rejects_nonsense():
    with pytest.raises(ValueError, match="checkpoints"):
        MinSpeedConfig(checkpoints=0)
    with pytest.raises(ValueError, match="checkpoints"):
        MinSpeedConfig(efficiency_checkpoints=0)
    with pytest.raises(ValueError, match="final_fraction"):
        MinSpeedConfig(final_fraction=0.0)


def test_an_expert_run_scores_every_quarter_and_its_record_both_leaderboards():
    """The expert completes a smoke route: four quarters scored, one event per slow quarter,
    LB1.0's infraction counts untouched, LB2.0's penalty from exactly those quarters."""
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors=None)
    result = run_episode(env, Expert(), seed=0, route="smoke/signal-left", reraise=True)
    summary = result.summary
    assert summary["status"] == "Completed"
    values = summary["min_speed_pct"]
    assert len(values) == 4 and len(summary["efficiency_pct"]) == 20
    slow = [e for e in result.events if e["type"] == "min_speed_infractions"]
    assert len(slow) == sum(v < 100.0 for v in values)
    assert "min_speed_infractions" not in summary["infractions"]
    r = record_from_episode(result, index=0, seed=0, suite="smoke", agent="expert")
    factor = np.prod([1.0 - 0.3 * (1.0 - v / 100.0) for v in values if v < 100.0])
    assert r.scores_lb2.score_penalty == pytest.approx(r.scores.score_penalty * factor)
    assert list(r.efficiency_pct) == summary["efficiency_pct"] and 0.0 <= r.comfort <= 1.0
