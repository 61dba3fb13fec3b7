"""An agent that raises after a few steps (evaluator tests)."""

import numpy as np

from pcsg_bench.agents.base import Agent


class CrashingAgent(Agent):
    name = "crashing"

    def __init__(self) -> None:
        self.steps = 0

    def reset(self, route_info: dict) -> None:
        self.steps = 0

    def act(self, obs: dict) -> np.ndarray:
        self.steps += 1
        if self.steps > 20:
            raise RuntimeError("boom at step 21")
        return np.array([0.0, 0.5, 0.0], dtype=np.float32)
