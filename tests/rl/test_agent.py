"""SB3Agent drives with exactly the policy's deterministic actions through the RL view."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from pcsg_bench.agents.registry import make_agent
from pcsg_bench.rl.agent import SB3Agent
from pcsg_bench.rl.train_config import RLTrainConfig
from pcsg_bench.rl.training import train_rl
from pcsg_bench.rl.wrappers import make_rl_env
from pcsg_bench.rollout import run_episode


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sb3") / "run"
    train_rl(
        RLTrainConfig(
            out=str(out),
            sensors=None,
            steps=128,
            envs=1,
            n_steps=64,
            batch_size=64,
            frame_stack=2,
            eval_every=0,
            progress=False,
        )
    )
    return out


def test_the_agent_acts_as_the_policy_on_the_wrapped_env(run):
    agent = make_agent("sb3", checkpoint=str(run))
    assert isinstance(agent, SB3Agent) and agent.sensors is None
    env = gym.make("PCSGUrban-v0", suite="smoke")
    wrapped = make_rl_env(agent.env_config, suite="smoke", training=False)
    obs, _ = env.reset(seed=4)
    rl_obs, _ = wrapped.reset(seed=4)
    agent.reset(env.unwrapped.route.public_info())
    for _ in range(15):
        action = agent.act(obs)
        policy, _ = agent.model.predict(rl_obs, deterministic=True)
        np.testing.assert_array_equal(action, agent.actions(policy))
        obs, *_ = env.step(action)
        rl_obs, *_ = wrapped.step(policy)
    # The frame stack restarts with each route.
    agent.reset(env.unwrapped.route.public_info())
    assert not agent._started


def test_an_episode_is_deterministic(run):
    env = gym.make("PCSGUrban-v0", suite="smoke")
    agent = SB3Agent(run / "model.zip")
    a = run_episode(env, agent, seed=1)
    b = run_episode(env, agent, seed=1)
    assert a.summary == b.summary and a.steps == b.steps


def test_bad_checkpoints_are_one_line_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no SB3 model"):
        SB3Agent(tmp_path)
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model"):
        SB3Agent(tmp_path)
    with pytest.raises(TypeError):
        SB3Agent()  # the checkpoint is required


def test_the_readme_names_import_from_the_package_lazily():
    import subprocess
    import sys

    code = (
        "import sys, pcsg_bench.rl as rl; assert 'stable_baselines3' not in sys.modules; "
        "from pcsg_bench.rl import make_rl_env, RLEnvConfig, RLWrapper; "
        "env = make_rl_env(RLEnvConfig(sensors=None)); env.reset(seed=0); print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
    import pcsg_bench.rl as rl

    with pytest.raises(AttributeError, match="no attribute"):
        rl.make_env  # noqa: B018
