"""The expert labels any state; driving on those labels through the learned agents' controller."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.expert.autopilot import Expert
from pcsg_bench.expert.labeller import ExpertLabeller
from pcsg_bench.expert.recorder import CollectConfig, plan_episodes, record_episode
from pcsg_bench.rollout import run_episode


def test_on_the_experts_own_states_the_labels_are_the_recorded_ones():
    # Drive the recording episode with the expert while a labeller shadows it: the labels it
    # computes by forking must be the waypoints the recorder derives from the expert's future.
    cfg = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small")
    plan = plan_episodes(cfg, 1)[0]
    recorded, _ = record_episode(cfg, plan)
    env = gym.make("PCSGUrban-v0", suite="smoke", route=plan.route_id).unwrapped
    obs, _ = env.reset(seed=plan.seed)
    driver, labeller = Expert(), ExpertLabeller()
    for agent in (driver, labeller):
        agent.bind(env)
        agent.reset(env.route.public_info())
    labels = []
    for step in range(5 * 12):
        action = driver.act(obs)
        labeller.observe(obs)
        if step % 5 == 0:
            labels.append(labeller.waypoints())
        obs, *_ = env.step(action)
    np.testing.assert_allclose(np.array(labels), recorded["waypoints"][:12], atol=1e-5)


def test_the_labels_of_a_state_off_the_experts_path_lead_back_to_its_lane():
    env = gym.make("PCSGUrban-v0", suite="smoke", route="smoke/stop-right").unwrapped
    obs, _ = env.reset(seed=0)
    labeller = ExpertLabeller()
    labeller.bind(env)
    labeller.reset(env.route.public_info())
    for _ in range(30):  # the learner drifts left with the throttle open
        labeller.observe(obs)
        obs, *_ = env.step(np.array([-0.08, 0.6, 0.0]))
    labeller.observe(obs)
    wp = labeller.waypoints()
    assert wp[0, 0] > 0 and wp[-1, 1] < -0.3, wp  # ahead, and steering back to the right


def _oracle_on_signal_left(max_steps: int | None):
    agent = make_agent("expert_waypoints")
    kwargs = {} if max_steps is None else {"max_episode_steps": max_steps}
    env = gym.make("PCSGUrban-v0", suite="smoke", route="smoke/signal-left", **kwargs)
    try:
        result = run_episode(env, agent, seed=0)
    finally:
        env.close()
    assert result.error is None, result.error
    assert not any(result.summary["infractions"].values()), result.summary["infractions"]
    assert agent.last_waypoints.shape == (4, 2)
    return result


def test_the_oracle_drives_off_without_infraction():
    # 15 s of the route (the whole route takes about 35 s of wall time: under -m slow).
    assert _oracle_on_signal_left(150).summary["route_completion"] > 15.0


@pytest.mark.slow
def test_the_oracle_completes_a_smoke_route_without_infraction():
    assert _oracle_on_signal_left(None).summary["status"] == "Completed"


@pytest.mark.slow
def test_the_oracle_drives_town05_long_like(tmp_path):
    """Labels and controller alone reach the expert's level (about 20 min on 2 cores)."""
    from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
    from pcsg_bench.leaderboard.results import load_results

    config = EvalConfig(
        routes="town05-long-like", agent="expert_waypoints", out=str(tmp_path), workers=2
    )
    results = load_results(evaluate(config, progress=False))
    assert results.data["_checkpoint"]["global_record"]["scores"]["score_composed"] >= 97.0
