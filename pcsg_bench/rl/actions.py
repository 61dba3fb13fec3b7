"""The RL action: what a policy outputs, mapped to ``PCSGUrban-v0``'s ``[steer, throttle, brake]``.

``"accel"`` (the default) gives the policy a 2-D box ``[steer, a]`` in [-1, 1]²: ``a > 0`` is
throttle ``a``, ``a < 0`` is brake ``-a``. A Gaussian policy over the env's 3-D box presses
throttle and brake together about half of the time, and braking wins in the vehicle model, so
exploration would mostly stand still. ``"raw"`` passes the env's action through.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from pcsg_bench.rl.env_config import RLEnvConfig

__all__ = ["ActionAdapter"]


class ActionAdapter:
    """Maps policy actions to env actions (one implementation for training and evaluation)."""

    def __init__(self, config: RLEnvConfig) -> None:
        self.mode = config.action
        if self.mode == "accel":
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(
                low=np.array([-1.0, 0.0, 0.0], dtype=np.float32),
                high=np.array([1.0, 1.0, 1.0], dtype=np.float32),
                dtype=np.float32,
            )

    def __call__(self, action: np.ndarray) -> np.ndarray:
        """The env action ``[steer, throttle, brake]`` (float32) of a policy action.

        The action is clipped to :attr:`action_space` first (SB3 clips PPO's Gaussian samples
        the same way; SAC's squashed ones are inside already).
        """
        a = np.clip(
            np.asarray(action, dtype=np.float32).reshape(self.action_space.shape),
            self.action_space.low,
            self.action_space.high,
        )
        if self.mode == "raw":
            return a
        steer, accel = float(a[0]), float(a[1])
        return np.array([steer, max(accel, 0.0), max(-accel, 0.0)], dtype=np.float32)
