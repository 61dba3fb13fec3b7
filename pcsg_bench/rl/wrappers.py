"""``RLWrapper``: ``PCSGUrban-v0`` as RL algorithms want it, and :func:`make_rl_env`.

The wrapper changes the observation (:mod:`pcsg_bench.rl.observation`) and the action
(:mod:`pcsg_bench.rl.actions`); rewards, termination and ``info`` are the env's (reward terms:
:class:`pcsg_bench.envs.urban_env.RewardConfig`, guide: ``docs/rl.md``). In training mode it
also truncates an episode whose route progress stalled for ``RLEnvConfig.stall_timeout``
(``info["stalled"] = True``), paying the env's ``route_failure`` reward as the env's own blocked
rule would: a truncation for free would make standing still the safest policy.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pcsg_bench.rl.actions import ActionAdapter
from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.observation import ObservationAdapter

__all__ = ["RLWrapper", "make_rl_env"]

ENV_ID = "PCSGUrban-v0"


class RLWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Channel-first uint8 images + one vector in, ``[steer, accel]`` (or the raw action) out.

    Args:
        env: A ``PCSGUrban-v0`` env built with ``sensors=config.sensors``.
        config: The RL view.
        training: Apply the training-only stall truncation.

    Raises:
        ValueError: When the env's sensor preset is not the config's.
    """

    def __init__(self, env: gym.Env, config: RLEnvConfig, training: bool = True) -> None:
        # Recorded in ``env.spec``, so Gymnasium can rebuild the wrapped env (``gym.make(spec)``).
        gym.utils.RecordConstructorArgs.__init__(self, config=config, training=training)
        gym.Wrapper.__init__(self, env)
        sensors = env.unwrapped.config.sensors
        if sensors != config.sensors:
            raise ValueError(
                f"RLWrapper with sensors={config.sensors!r} needs an env built with that preset, "
                f"got sensors={sensors!r}"
            )
        self.config = config
        self.training = training
        self.observations = ObservationAdapter(config)
        self.actions = ActionAdapter(config)
        self.observation_space = self.observations.observation_space
        self.action_space = self.actions.action_space
        self._best_progress = 0.0
        self._progress_time = 0.0

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._best_progress = 0.0
        self._progress_time = 0.0
        return self.observations.reset(obs), info

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(self.actions(action))
        if self.training and self._stalled(info) and not (terminated or truncated):
            truncated = True
            failure = self.env.unwrapped.config.reward.route_failure
            reward += failure
            rewards = {
                **info["rewards"],
                "route_failure": info["rewards"]["route_failure"] + failure,
            }
            info = {**info, "stalled": True, "rewards": rewards}
        return self.observations.step(obs), reward, terminated, truncated, info

    def _stalled(self, info: dict[str, Any]) -> bool:
        cfg = self.config
        if cfg.stall_timeout <= 0:
            return False
        if info["route_completion_m"] >= self._best_progress + cfg.min_progress:
            self._best_progress = info["route_completion_m"]
            self._progress_time = info["time"]
        return info["time"] - self._progress_time >= cfg.stall_timeout


def make_rl_env(
    config: RLEnvConfig, suite: str = "training", training: bool = True, **env_kwargs: Any
) -> RLWrapper:
    """``gym.make("PCSGUrban-v0", suite=suite, sensors=config.sensors, **env_kwargs)``, wrapped.

    Args:
        config: The RL view (its ``sensors`` builds the env).
        suite: Route suite (name or suite file).
        training: Apply the training-only stall truncation.
        env_kwargs: Further ``PCSGUrban-v0`` arguments (``route``, ``town``, densities ...).

    The id is registered on ``import pcsg_bench``, which importing this module implies.
    """
    env = gym.make(ENV_ID, suite=suite, sensors=config.sensors, **env_kwargs)
    return RLWrapper(env, config, training=training)
