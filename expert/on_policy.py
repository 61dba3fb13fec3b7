"""On-policy driving for expert relabelling (DAgger; DA-RB's critical states).

:class:`OnPolicyDriver` drives an episode with a *learner* (a trained checkpoint's agent) while
the expert shadows it (:class:`~pcsg_bench.expert.labeller.ExpertLabeller`): at every step the
expert's control for the learner's state is computed, and with probability ``beta`` it is the one
executed (DAgger's mixture π = β π* + (1 − β) π̂; β = 0 drives the learner alone). The recorder
(``pcsg-bench collect --policy CHECKPOINT``) then labels each recorded state with the expert's
waypoints *from that state* and its control, so the dataset holds the states the learner gets
into, labelled with how the expert gets out of them.

A state is *critical* (DA-RB, Prakash et al. CVPR 2020: the states where the learner's decision
departs from the expert's) when the learner brakes and the expert does not (or the other way
round), or when their desired speeds differ by more than ``critical_speed``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent
from pcsg_bench.expert.labeller import ExpertLabeller

__all__ = ["OnPolicyDriver"]

BRAKE_ON = 0.5  # a control's brake above this counts as braking


class OnPolicyDriver(Agent):
    """The learner drives, β-mixed with the expert, which shadows and labels (module docstring).

    Args:
        learner: The driving agent (e.g. ``make_agent("pcsg", checkpoint=...)``).
        labeller: The shadowing expert.
        beta: Probability per step that the expert's control is executed [-].
        seed: Seed of the β draws [-].
        critical_speed: Desired-speed difference above which a state is critical [m/s].
    """

    name = "on_policy"
    privileged = True

    def __init__(
        self,
        learner: Agent,
        labeller: ExpertLabeller,
        beta: float = 0.0,
        seed: int = 0,
        critical_speed: float = 1.0,
    ) -> None:
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta}")
        self.learner, self.labeller = learner, labeller
        self.beta, self.critical_speed = float(beta), float(critical_speed)
        self.sensors = learner.sensors
        self._rng = np.random.default_rng(seed)
        self.expert_steps = self.steps = 0
        self.critical = False

    def bind(self, env: Any) -> None:
        self.labeller.bind(env)
        if self.learner.privileged:
            self.learner.bind(env)

    def reset(self, route_info: dict) -> None:
        self.labeller.reset(route_info)
        self.learner.reset(route_info)
        self.expert_steps = self.steps = 0

    def act(self, obs: dict) -> np.ndarray:
        expert = self.labeller.observe(obs)
        learner = np.asarray(self.learner.act(obs), dtype=np.float64)
        self.critical = self._disagree(learner, expert)
        self.steps += 1
        if self._rng.random() < self.beta:
            self.expert_steps += 1
            return expert.astype(np.float32)
        return learner.astype(np.float32)

    @property
    def expert_control(self) -> np.ndarray:
        """The expert's control in the state last acted in (the recorded ``control`` label)."""
        return self.labeller.action

    def _disagree(self, learner: np.ndarray, expert: np.ndarray) -> bool:
        if (learner[2] > BRAKE_ON) != (expert[2] > BRAKE_ON):
            return True
        controller = getattr(self.learner, "controller", None)
        desired = getattr(controller, "last", {}).get("desired_speed")
        if desired is None:
            return False
        return abs(float(desired) - float(self.labeller.expert.target_speed)) > self.critical_speed
