"""SB3 callbacks of ``rl train``: atomic checkpoints, a driving-score evaluation, episode stats.

SB3's own ``CheckpointCallback`` and ``EvalCallback`` write zips in place (a crash mid-save leaves
a broken file that ``--resume`` would pick) and rank models by mean reward; the benchmark ranks
by driving score, so :class:`DrivingEvalCallback` runs the evaluator's episode loop
(:func:`pcsg_bench.rollout.run_episode`) and scores each route with the LB1.0 rules.
"""

from __future__ import annotations

import json
import re
from abc import abstractmethod
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from pcsg_bench.core.atomic import atomic_write, write_json_atomic
from pcsg_bench.rl.agent import ALGO_KEY, ENV_CONFIG_FILE, ENV_KEY, MODEL_FILE, SB3Agent
from pcsg_bench.rl.env_config import RLEnvConfig

__all__ = [
    "CHECKPOINT_DIR",
    "AtomicCheckpointCallback",
    "DrivingEvalCallback",
    "EpisodeStatsCallback",
    "latest_checkpoint",
    "save_model",
]

#: Checkpoints of a run: ``checkpoints/step_000010000.zip`` (+ SAC's replay buffer).
CHECKPOINT_DIR = "checkpoints"
_CHECKPOINT = re.compile(r"step_(\d+)\.zip$")
REPLAY_BUFFER_FILE = "replay_buffer.pkl"
#: The best model by evaluation driving score.
BEST_DIR = "best"
EVALUATIONS_FILE = "evaluations.jsonl"


def save_model(model: Any, env_config: RLEnvConfig, algo: str, path: Path) -> Path:
    """Save ``model`` atomically at ``path`` with the RL view in the zip and beside it."""
    setattr(model, ENV_KEY, env_config.to_dict())
    setattr(model, ALGO_KEY, algo)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, model.save)
    write_json_atomic(path.parent / ENV_CONFIG_FILE, {"env": env_config.to_dict(), "algo": algo})
    return path


def latest_checkpoint(run: Path) -> tuple[int, Path] | None:
    """The highest-step checkpoint of a run, as ``(step, path)``; None when there is none."""
    found = [
        (int(m.group(1)), p)
        for p in (run / CHECKPOINT_DIR).glob("step_*.zip")
        if (m := _CHECKPOINT.search(p.name))
    ]
    return max(found) if found else None


class _EveryNSteps(BaseCallback):
    """Calls :meth:`fire` each time the step count passes a multiple of ``every`` (resumes too)."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self._next = 0

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self.fire()
            self._next += self.every
        return True

    @abstractmethod
    def fire(self) -> None:
        """The periodic work."""


class AtomicCheckpointCallback(_EveryNSteps):
    """Save ``checkpoints/step_N.zip`` every ``every`` steps (and SAC's replay buffer)."""

    def __init__(self, run: Path, every: int, env_config: RLEnvConfig, algo: str) -> None:
        super().__init__(every)
        self.run, self.env_config, self.algo = run, env_config, algo

    def fire(self) -> None:
        self.save()

    def save(self) -> Path:
        """Write the checkpoint of the current step now."""
        path = self.run / CHECKPOINT_DIR / f"step_{self.num_timesteps:09d}.zip"
        save_model(self.model, self.env_config, self.algo, path)
        if hasattr(self.model, "replay_buffer"):
            # One buffer (the latest): a small-sensor SAC buffer is gigabytes.
            buffer = self.run / CHECKPOINT_DIR / REPLAY_BUFFER_FILE
            atomic_write(buffer, self.model.save_replay_buffer)
        return path


class EpisodeStatsCallback(BaseCallback):
    """Log the mean route completion of the last 100 training episodes (from SB3's ``Monitor``)."""

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        done = [e["route_completion"] for e in self.model.ep_info_buffer if "route_completion" in e]
        if done:
            self.logger.record("rollout/ep_route_completion_mean", float(np.mean(done)))


class DrivingEvalCallback(_EveryNSteps):
    """Drive ``episodes`` routes of ``suite`` every ``every`` steps and at the end of training;
    keep the best model by DS (so a run shorter than ``every`` still has ``best/``).

    Route ``i`` of the suite (cyclically) is driven with reset seed ``seed + i``, the same
    routes and seeds each time, so evaluations compare. Each evaluation is logged
    (``eval/driving_score``, ``eval/route_completion``) and appended to ``evaluations.jsonl``.
    """

    def __init__(
        self,
        run: Path,
        suite: str,
        every: int,
        episodes: int,
        seed: int,
        env_config: RLEnvConfig,
        algo: str,
    ) -> None:
        super().__init__(every)
        self.run, self.suite, self.episodes, self.seed = run, suite, episodes, seed
        self.env_config, self.algo = env_config, algo
        self.best = _best_score(run / EVALUATIONS_FILE)
        self._env = None
        self._evaluated_at: int | None = None

    def fire(self) -> None:
        self.evaluate()

    def _on_training_end(self) -> None:
        if self._evaluated_at != self.num_timesteps:  # the final model, unless just evaluated
            self.evaluate()
        if self._env is not None:
            self._env.close()

    def evaluate(self) -> dict[str, float]:
        """Evaluate the current policy now; returns the logged means."""
        import gymnasium as gym

        from pcsg_bench.rl.scoring import episode_scores
        from pcsg_bench.rollout import run_episode

        if self._env is None:
            self._env = gym.make("PCSGUrban-v0", suite=self.suite, sensors=self.env_config.sensors)
        agent = SB3Agent.from_model(self.model, self.env_config)
        routes = self._env.unwrapped.suite.routes
        scores = [
            episode_scores(
                run_episode(
                    self._env, agent, self.seed + i, route=routes[i % len(routes)].route_id
                ),
                self.suite,
            )
            for i in range(self.episodes)
        ]
        means = {k: float(np.mean([s[k] for s in scores])) for k in scores[0]}
        for key, value in means.items():
            self.logger.record(f"eval/{key}", value)
        self._evaluated_at = self.num_timesteps
        entry = {"step": self.num_timesteps, **means}
        with open(self.run / EVALUATIONS_FILE, "a") as f:
            f.write(json.dumps(entry) + "\n")
        if self.best is None or means["driving_score"] > self.best:
            self.best = means["driving_score"]
            save_model(self.model, self.env_config, self.algo, self.run / BEST_DIR / MODEL_FILE)
        return means


def _best_score(path: Path) -> float | None:
    """The best evaluation driving score a resumed run had reached."""
    if not path.is_file():
        return None
    scores = [json.loads(line)["driving_score"] for line in path.read_text().splitlines() if line]
    return max(scores) if scores else None
