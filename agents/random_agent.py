"""The ``random`` reference agent: uniformly random controls (a lower bound for every metric)."""

from __future__ import annotations

import numpy as np

from pcsg_bench.agents.base import Agent

__all__ = ["RandomAgent"]


class RandomAgent(Agent):
    """Draws ``[steer, throttle, brake]`` uniformly from the action box at every step.

    Args:
        seed: Seed of its own generator (re-seeded at every :meth:`reset` from this seed and the
            route id, so a run is reproducible).
    """

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self, route_info: dict) -> None:
        key = sum(ord(c) for c in str(route_info.get("route_id", "")))
        self._rng = np.random.default_rng([self.seed, key])

    def act(self, obs: dict) -> np.ndarray:
        return np.array(
            [self._rng.uniform(-1, 1), self._rng.uniform(0, 1), self._rng.uniform(0, 1)],
            dtype=np.float32,
        )
