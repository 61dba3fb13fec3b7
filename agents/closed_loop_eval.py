"""Closed-loop model selection during training: drive the epoch's model, keep its driving score.

The validation loss of an imitation model says little about how it drives: the ladder's models
of ``results/ladder`` had their best validation L1 and drove 5 % of their routes. With
``TrainConfig.eval_every`` = E, every E-th epoch (and the last) the run saves the epoch's
weights to a temporary checkpoint, drives it on ``eval_suite`` (evaluation seed 0, exactly as
``pcsg-bench evaluate --seeds 1`` would) and records

* ``eval_driving_score``, ``eval_route_completion`` [%], ``eval_infraction_penalty`` [-], the
  global record of that evaluation, and ``eval_runs``, ``eval_time_s``, in ``metrics.jsonl`` and
  TensorBoard (``eval/driving_score`` ...);
* the evaluation itself in ``RUN/eval/epoch-NNNN/results.json`` (the leaderboard layout: ``pcsg-bench
  leaderboard RUN/eval/epoch-*`` tables the epochs side by side).

With ``best_metric = "driving_score"``, ``best/`` is the epoch that drove best. The temporary
checkpoint is removed after its evaluation (``last/`` and ``best/`` hold the weights, as
without evaluations); an epoch redone after a crash evaluates again into a clean folder.

The driving itself lives above this layer (the leaderboard's evaluator, which reads the agents):
:func:`~pcsg_bench.agents.training.train` takes it as an :data:`Evaluator` —
``pcsg_bench.leaderboard.checkpoint_eval.CheckpointEvaluator`` is the one ``pcsg-bench train``
passes.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from torch import nn

from pcsg_bench.agents.checkpoint import save_checkpoint
from pcsg_bench.agents.train_config import TrainConfig

__all__ = ["EVAL_DIR", "EVAL_KEYS", "ClosedLoopScores", "Evaluator", "eval_due", "evaluate_epoch"]

#: The run's sub-folder of the evaluations (``epoch-NNNN/results.json`` each).
EVAL_DIR = "eval"
#: The ``metrics.jsonl`` keys of an evaluation (None in the epochs without one).
EVAL_KEYS = (
    "eval_driving_score",
    "eval_route_completion",
    "eval_infraction_penalty",
    "eval_runs",
    "eval_time_s",
)


@dataclass(frozen=True)
class ClosedLoopScores:
    """The global record of one evaluation (the leaderboard's averages over its route runs).

    Attributes:
        driving_score: Average driving score [%].
        route_completion: Average route completion [%].
        infraction_penalty: Average infraction penalty [-].
        runs: Route runs driven [-].
    """

    driving_score: float
    route_completion: float
    infraction_penalty: float
    runs: int


#: Drives the checkpoint at the first path, writes the evaluation into the second (a folder that
#: does not exist yet) and returns its global scores.
Evaluator = Callable[[Path, Path], ClosedLoopScores]


def eval_due(config: TrainConfig, epoch: int) -> bool:
    """Whether ``epoch`` is evaluated: every ``eval_every``-th, and the run's last."""
    every = config.eval_every
    return bool(every) and (epoch % every == 0 or epoch == config.epochs)


def evaluate_epoch(
    evaluator: Evaluator,
    model: nn.Module,
    model_config: Any,
    metadata: Mapping[str, Any],
    out: Path,
    epoch: int,
) -> dict[str, Any]:
    """Drive the epoch's ``model`` with ``evaluator``; returns its :data:`EVAL_KEYS` values.

    Args:
        evaluator: What drives the checkpoint (see :data:`Evaluator`).
        model: The network, as it is at the end of ``epoch``.
        model_config: Its config (saved with the temporary checkpoint).
        metadata: The checkpoint metadata of the epoch.
        out: The run directory (the evaluation goes to ``out/eval/epoch-NNNN``).
        epoch: The finished epoch.
    """
    folder = out / EVAL_DIR / f"epoch-{epoch:04d}"
    if folder.exists():  # an epoch redone after a crash: its earlier evaluation is redone too
        shutil.rmtree(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=".checkpoint-", dir=folder.parent) as tmp:
        checkpoint = Path(tmp) / f"epoch-{epoch:04d}"
        save_checkpoint(checkpoint, model, model_config, {**metadata, "epoch": epoch})
        scores = evaluator(checkpoint, folder)
    return {
        "eval_driving_score": float(scores.driving_score),
        "eval_route_completion": float(scores.route_completion),
        "eval_infraction_penalty": float(scores.infraction_penalty),
        "eval_runs": int(scores.runs),
        "eval_time_s": time.perf_counter() - t0,
    }
