"""RLWrapper: a valid Gymnasium / SB3 env; the stall truncation only while training."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.wrappers import RLWrapper, make_rl_env


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
@pytest.mark.parametrize("sensors", [None, "small"])
def test_gymnasium_and_sb3_checkers_pass(sensors):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make_rl_env(RLEnvConfig(sensors=sensors), suite="smoke")
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)
    rebuilt = gym.make(env.spec)  # the wrapper is recorded in the spec
    assert isinstance(rebuilt, RLWrapper) and rebuilt.config == env.config


def test_an_env_with_other_sensors_is_refused():
    with pytest.raises(ValueError, match="sensors='small'"):
        RLWrapper(gym.make("PCSGUrban-v0", suite="smoke"), RLEnvConfig(sensors="small"))


def _drive_standing(env: gym.Env, steps: int) -> tuple[int, dict]:
    """Brake for up to ``steps`` steps: the number of steps until the episode ended, its info."""
    env.reset(seed=0)
    for i in range(1, steps + 1):
        _, _, terminated, truncated, info = env.step(np.array([0.0, -1.0], dtype=np.float32))
        if terminated or truncated:
            return i, info
    return steps, {}


def test_standing_still_is_truncated_after_the_stall_timeout_when_training():
    config = RLEnvConfig(sensors=None, stall_timeout=2.0)
    env = make_rl_env(config, suite="smoke", training=True)
    env.reset(seed=0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated) and steps < 100:
        _, reward, terminated, truncated, info = env.step(np.array([0.0, -1.0], dtype=np.float32))
        steps += 1
    assert steps == 20 and truncated and info["stalled"] is True  # 2 s at 10 Hz
    # It ends like the env's blocked rule: the route_failure reward is paid.
    assert info["rewards"]["route_failure"] == reward == env.unwrapped.config.reward.route_failure
    steps, info = _drive_standing(make_rl_env(config, suite="smoke", training=False), 100)
    assert steps == 100 and "stalled" not in info


def test_rewards_and_info_are_the_envs():
    config = RLEnvConfig(sensors=None)
    env = make_rl_env(config, suite="smoke", route=0)
    env.reset(seed=3)
    _, reward, _, _, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
    assert reward == pytest.approx(sum(info["rewards"].values()))
    assert info["route_id"] == "smoke/signal-left"
