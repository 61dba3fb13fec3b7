"""A learned-agent stand-in for leaderboard tests: a "checkpoint" folder sets its throttle.

Real checkpoints take a training run to make; this one is a folder with ``throttle.json``. The
agent drives straight for :data:`STEPS` steps and then raises, so an evaluation of a smoke route
takes a fraction of a second and two checkpoints give two different route completions.
"""

import json
from pathlib import Path

import numpy as np

from pcsg_bench.agents.base import Agent

#: Steps driven before the agent gives up (raises): the route ends "Failed - Agent crashed".
STEPS = 30


def make_checkpoint(folder: Path, throttle: float) -> Path:
    """A checkpoint folder for :class:`ThrottleAgent`."""
    folder.mkdir(parents=True)
    (folder / "throttle.json").write_text(json.dumps({"throttle": throttle}))
    return folder


class ThrottleAgent(Agent):
    name = "throttle"

    def __init__(self, checkpoint: str) -> None:
        self.throttle = float(
            json.loads((Path(checkpoint) / "throttle.json").read_text())["throttle"]
        )
        self.steps = 0

    def reset(self, route_info: dict) -> None:
        self.steps = 0

    def act(self, obs: dict) -> np.ndarray:
        self.steps += 1
        if self.steps > STEPS:
            raise RuntimeError("end of the scripted drive")
        return np.array([0.0, self.throttle, 0.0], dtype=np.float32)


class SensingThrottleAgent(ThrottleAgent):
    """The same drive, observing the ``small`` sensors (their preset goes into results.json)."""

    name = "sensing-throttle"
    sensors = "small"


class StandingAgent(Agent):
    """Brakes at every step: it stands at the start until the route ends "blocked"."""

    name = "standing"

    def reset(self, route_info: dict) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        return np.array([0.0, 0.0, 1.0], dtype=np.float32)
