"""The configuration of an RL training run (:class:`RLTrainConfig`, the ``pcsg-bench rl train`` options)."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from pcsg_bench.agents.config_dict import DictConfig
from pcsg_bench.core.bounds import MAX_RL_STEPS, check_at_most
from pcsg_bench.rl.agent import ALGORITHMS
from pcsg_bench.rl.env_config import RLEnvConfig

__all__ = ["VEC_ENV_KINDS", "RLTrainConfig"]

#: ``RLTrainConfig.vec``: how the training envs run.
VEC_ENV_KINDS = ("auto", "dummy", "subproc")
#: Fields that may change when a run is resumed (the budget and the display).
RESUMABLE_CHANGES = ("steps", "progress", "resume")


@dataclass(frozen=True)
class RLTrainConfig(DictConfig):
    """Everything that defines an RL run on ``PCSGUrban-v0`` with stable-baselines3.

    Attributes:
        out: Run directory receiving model.zip, checkpoints, TensorBoard logs and metrics.
        algo: SB3 algorithm: "ppo" or "sac".
        sensors: Sensor preset the policy sees ("small", "paper"); None = measurements only.
        steps: Total environment steps of the run (over all envs) [steps].
        envs: Parallel training environments.
        vec: "dummy" (envs in this process), "subproc" (one process each) or "auto": subproc with
            sensors and more than one env, where rendering dominates a step, else dummy
            (measured in docs/rl.md).
        suite: Route suite the training episodes draw from.
        eval_suite: Route suite of the periodic evaluation (driving score, route completion).
        eval_every: Evaluate every this many steps and at the end of the run [steps]; 0 = never.
        eval_episodes: Episodes (routes) per evaluation.
        checkpoint_every: Save a checkpoint every this many steps [steps]; 0 = only at the end.
        seed: Seed of the policy, the envs (env i resets with seed + i) and the evaluation.
        frame_stack: Consecutive frames the policy sees [frames].
        action: "accel" ([steer, acceleration]) or "raw" ([steer, throttle, brake]).
        stall_timeout: Truncate a training episode after this long without progress [s]; 0 = off.
        learning_rate: Adam learning rate.
        log_std_init: PPO: initial log standard deviation of the Gaussian actions; -0.5 (σ ≈ 0.6
            instead of SB3's 1) keeps early steering noise from ending most episodes in a
            deviation before any progress is made.
        n_steps: PPO: steps per env per rollout [steps].
        n_epochs: PPO: passes over each rollout (4, as SB3's and CleanRL's Atari settings; the
            image networks' backward pass dominates a CPU step).
        batch_size: Minibatch size [samples].
        gamma: Discount factor per 0.1 s step.
        buffer_size: SAC: replay buffer capacity [transitions] (a ``small`` observation is
            ~70 kB, stored twice: 20,000 ≈ 2.8 GB).
        learning_starts: SAC: steps of random actions before learning [steps].
        device: Torch device ("auto", "cpu", "cuda").
        threads: Torch CPU threads of the learner; None = torch's default. One suits the
            small networks here and leaves the other cores to the envs.
        progress: Show a progress bar.
        resume: Continue the run in ``out`` from its last checkpoint (``steps`` may grow).
    """

    out: str
    algo: str = "ppo"
    sensors: str | None = "small"
    steps: int = 100_000
    envs: int = 2
    vec: str = "auto"
    suite: str = "training"
    eval_suite: str = "smoke"
    eval_every: int = 10_000
    eval_episodes: int = 2
    checkpoint_every: int = 10_000
    seed: int = 0
    frame_stack: int = 1
    action: str = "accel"
    stall_timeout: float = 20.0
    learning_rate: float = 3e-4
    log_std_init: float = -0.5
    n_steps: int = 512
    n_epochs: int = 4
    batch_size: int = 256
    gamma: float = 0.99
    buffer_size: int = 20_000
    learning_starts: int = 1_000
    device: str = "auto"
    threads: int | None = 1
    progress: bool = True
    resume: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", os.fspath(self.out))
        if not self.out:
            raise ValueError("RLTrainConfig.out must name the run directory")
        if self.algo not in ALGORITHMS:
            raise ValueError(f"RLTrainConfig.algo must be one of {ALGORITHMS}, got {self.algo!r}")
        if self.vec not in VEC_ENV_KINDS:
            raise ValueError(f"RLTrainConfig.vec must be one of {VEC_ENV_KINDS}, got {self.vec!r}")
        if not re.fullmatch(r"auto|cpu|cuda(:\d+)?", self.device):
            raise ValueError(
                f"RLTrainConfig.device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {self.device!r}"
            )
        for name in (
            "steps",
            "envs",
            "eval_episodes",
            "n_steps",
            "n_epochs",
            "batch_size",
            "buffer_size",
        ):
            _check_int(name, getattr(self, name), 1)
        check_at_most("RLTrainConfig.steps", self.steps, MAX_RL_STEPS, "steps")
        for name in ("eval_every", "checkpoint_every", "seed", "learning_starts"):
            _check_int(name, getattr(self, name), 0)
        if self.threads is not None:
            _check_int("threads", self.threads, 1)
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"RLTrainConfig.learning_rate must be > 0, got {self.learning_rate}")
        if not math.isfinite(self.log_std_init):
            raise ValueError(f"RLTrainConfig.log_std_init must be finite, got {self.log_std_init}")
        if not (0.0 < self.gamma <= 1.0):
            raise ValueError(f"RLTrainConfig.gamma must be in (0, 1], got {self.gamma}")
        from pcsg_bench.envs.suites import get_suite

        get_suite(self.suite)  # raises with the valid names
        get_suite(self.eval_suite)
        self.env_config()  # validates sensors, frame_stack, action, stall_timeout

    def env_config(self) -> RLEnvConfig:
        """The RL view of this run (stored with every model it saves)."""
        return RLEnvConfig(
            sensors=self.sensors,
            frame_stack=self.frame_stack,
            action=self.action,
            stall_timeout=self.stall_timeout,
        )

    def resume_differences(self, stored: RLTrainConfig) -> list[str]:
        """The fields (other than the budget and display) where ``stored`` differs from this."""
        mine, theirs = self.to_dict(), stored.to_dict()
        return [
            f"{k}: {theirs[k]!r} -> {mine[k]!r}"
            for k in mine
            if k not in RESUMABLE_CHANGES and mine[k] != theirs[k]
        ]


def _check_int(name: str, value: object, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"RLTrainConfig.{name} must be an integer >= {minimum}, got {value!r}")
