"""The expert as a labeller of any state, and the oracle driver built on it.

A recorded frame's ``waypoints`` are the expert's own next 2 s (its rear-axle poses at +0.5 …
+2.0 s, :mod:`pcsg_bench.expert.recorder`). :class:`ExpertLabeller` gives the same label for a
state the expert did *not* drive into — a learner's, for on-policy relabelling (DAgger, DA-RB) —
exactly: it forks the running episode (:meth:`PCSGUrbanEnv.fork_with`, traffic, scenarios and
random generators included), lets a copy of the expert drive the fork for 2 s and reads its poses.
The expert itself *shadows* the episode: it is asked for its control at every step (which keeps
its state, its PIDs and stop-sign and light memories, that of an expert present all along) but
that control is not executed.

:class:`ExpertWaypointAgent` (``expert_waypoints`` in the agent registry) drives with those labels
through the learned agents' :class:`~pcsg_bench.agents.controller.WaypointController`: a model
that predicted its labels perfectly. It is the ceiling of the imitation recipe and a diagnostic —
where it fails, the fault is the labels or the controller, not the network.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent
from pcsg_bench.agents.controller import ControllerConfig, WaypointController
from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.expert.autopilot import Expert, ExpertConfig
from pcsg_bench.expert.recorder import N_WAYPOINTS, RECORD_EVERY

__all__ = ["ExpertLabeller", "ExpertWaypointAgent"]


class ExpertLabeller:
    """The expert shadowing an episode, labelling its current state on request.

    Args:
        expert: The expert to shadow with (default: ``Expert()``, the one that records datasets).
    """

    def __init__(self, expert: Expert | None = None) -> None:
        self.expert = expert or Expert()
        self.env: Any = None
        self._action: np.ndarray | None = None

    def bind(self, env: Any) -> None:
        """Attach to the (unwrapped) env's new episode."""
        self.env = env
        self.expert.bind(env)
        self._action = None

    def reset(self, route_info: dict) -> None:
        """Start a route (after :meth:`bind`)."""
        self.expert.reset(route_info)

    def observe(self, obs: dict) -> np.ndarray:
        """The expert's control in this state (not executed: its state follows the episode)."""
        self._action = np.asarray(self.expert.act(obs), dtype=np.float64)
        return self._action

    @property
    def action(self) -> np.ndarray:
        """The expert's control in the state last :meth:`observe`-d.

        Raises:
            RuntimeError: Before :meth:`observe`.
        """
        if self._action is None:
            raise RuntimeError("ExpertLabeller.action needs observe(obs) first")
        return self._action

    def waypoints(self) -> np.ndarray:
        """(4, 2) float32: the expert's rear-axle positions +0.5 … +2.0 s from the state last
        :meth:`observe`-d, in its ego frame (x forward, y left) — a recorded frame's label.

        Where the fork's episode ends before +2 s (the route completed, say), the expert's
        last pose is continued at its last speed and heading: a car at the end of its route
        does not stop there.

        Raises:
            RuntimeError: Before :meth:`observe`.
        """
        action = self.action
        ego = self.env.world.ego
        origin, heading = ego.rear_axle, float(ego.heading)
        fork, (expert,) = self.env.fork_with(self.expert)
        poses: list[np.ndarray] = []
        ended = 0
        for step in range(1, RECORD_EVERY * N_WAYPOINTS + 1):
            if not ended:
                obs, _r, term, trunc, _info = fork.step(action)
                if term or trunc:
                    ended = step
                    car = fork.world.ego
                    end, h = np.array(car.rear_axle), float(car.heading)
                    velocity = float(car.speed) * np.array([np.cos(h), np.sin(h)])
                else:
                    action = expert.act(obs)
            if step % RECORD_EVERY == 0:
                if ended:
                    poses.append(end + velocity * (step - ended) * fork.world.dt)
                else:
                    poses.append(np.array(fork.world.ego.rear_axle))
        return world_to_ego(np.array(poses), origin, heading).astype(np.float32)


class ExpertWaypointAgent(Agent):
    """Drives with the expert's own waypoints of every state through the learned agents'
    controller (``expert_waypoints``; see the module docstring).

    Args:
        expert: Expert config of the labeller (default: the recording expert).
        controller: Waypoint controller constants (default: the learned agents').
    """

    name = "expert_waypoints"
    privileged = True
    sensors = None

    def __init__(
        self, expert: ExpertConfig | None = None, controller: ControllerConfig | None = None
    ) -> None:
        self.labeller = ExpertLabeller(Expert(expert))
        self.controller = WaypointController(controller)
        self.last_waypoints: np.ndarray | None = None

    def bind(self, env: Any) -> None:
        self.labeller.bind(env)

    def reset(self, route_info: dict) -> None:
        self.labeller.reset(route_info)
        self.controller.reset()

    def act(self, obs: dict) -> np.ndarray:
        self.labeller.observe(obs)
        self.last_waypoints = self.labeller.waypoints()
        speed = float(np.asarray(obs["measurements"], dtype=np.float64)[0])
        return self.controller.control(self.last_waypoints, speed)
