"""The shared episode loop: hooks see every step, the action hook decides what is stepped."""

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401  (registers the env)
from pcsg_bench.agents.base import Agent
from pcsg_bench.rollout import run_episode


class _Brake(Agent):
    """Stands still: full brake every step, for a short route that ends by the step limit."""

    name = "brake"

    def __init__(self, fail_at: int | None = None) -> None:
        self.fail_at = fail_at
        self.calls = 0

    def act(self, obs: dict) -> np.ndarray:
        self.calls += 1
        if self.fail_at is not None and self.calls >= self.fail_at:
            raise RuntimeError("boom")
        return np.array([0.0, 0.0, 1.0], dtype=np.float64)


def _env():
    return gym.make("PCSGUrban-v0", suite="smoke", max_episode_steps=12)


def test_the_action_hook_gets_the_float32_action_and_its_return_is_stepped():
    env = _env()
    seen: list[np.ndarray] = []

    def on_action(_env, obs, action):
        seen.append(action)
        assert "measurements" in obs
        return np.array([0.0, 1.0, 0.0])  # full throttle instead of the agent's brake

    result = run_episode(env, _Brake(), seed=0, route=0, on_action=on_action)
    env.close()
    assert result.error is None
    assert len(seen) == result.steps == 12
    assert all(a.dtype == np.float32 and a.tolist() == [0.0, 0.0, 1.0] for a in seen)
    assert result.summary["driven_m"] > 0.0  # the hook's throttle was executed


def test_errors_are_recorded_or_reraised():
    env = _env()
    result = run_episode(env, _Brake(fail_at=3), seed=0, route=0)
    assert result.error == "RuntimeError: boom" and result.steps == 2
    with pytest.raises(RuntimeError, match="boom"):
        run_episode(env, _Brake(fail_at=3), seed=0, route=0, reraise=True)
    env.close()
