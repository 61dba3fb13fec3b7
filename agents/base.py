"""The Agent protocol: how the evaluator, the recorder and users drive ``PCSGUrban-v0``.

An agent has a ``name``, declares the sensor preset it needs (``sensors``, like CARLA agents'
``sensors()``; ``None`` = measurements only), is :meth:`Agent.reset` with the route's public
information (sparse goals and commands, length) and maps observations to actions with
:meth:`Agent.act`. Privileged agents (the expert) read the simulator's state; they get it through
the single method :meth:`Agent.bind`, called by the evaluator after every ``env.reset``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

__all__ = ["Agent"]


class Agent(ABC):
    """Base class of every driving agent.

    Attributes:
        name: Short name shown in leaderboards.
        sensors: Sensor preset the agent needs, or ``None``.
        privileged: Whether the agent reads the world state (then :meth:`bind` is called).
    """

    name: str = "agent"
    sensors: str | None = None
    privileged: bool = False

    def bind(self, env: Any) -> None:
        """Give a privileged agent the (unwrapped) env of the new episode.

        Called after ``env.reset`` and before :meth:`reset`. The env exposes ``world`` (the
        simulator), ``route`` and ``criteria``. Non-privileged agents must not override this.
        """
        if self.privileged:
            raise NotImplementedError(f"privileged agent {self.name!r} must implement bind()")

    def reset(self, route_info: dict) -> None:  # noqa: B027 - optional hook
        """Start a new route. ``route_info``: ``Route.public_info()`` (goals, commands, length)."""

    @abstractmethod
    def act(self, obs: dict) -> np.ndarray:
        """Map an observation to ``[steer, throttle, brake]`` (float32)."""
