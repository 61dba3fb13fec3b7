"""The evaluator that ``train --eval-every`` calls: one leaderboard evaluation of a checkpoint.

:class:`CheckpointEvaluator` is an :data:`~pcsg_bench.agents.closed_loop_eval.Evaluator`: it
drives a training checkpoint on a suite with :func:`~pcsg_bench.leaderboard.evaluator.evaluate`
(evaluation seed 0, the suite's first ``routes`` routes) and returns the global record. So the
driving score logged during training is exactly what ``pcsg-bench evaluate --seeds 1`` gives for
that checkpoint, and each evaluation is a ``results.json`` that ``pcsg-bench leaderboard``
reads.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from pcsg_bench.agents.closed_loop_eval import ClosedLoopScores
from pcsg_bench.agents.train_config import TrainConfig

__all__ = ["CheckpointEvaluator"]


@dataclass(frozen=True)
class CheckpointEvaluator:
    """Drive checkpoints of one model kind on a suite (a picklable callable: DDP ranks take it).

    Attributes:
        agent: The registered agent that drives the checkpoint ("pcsg", "late_fusion", ...).
        suite: Route suite name or file.
        routes: The suite's first this many routes [-]; 0 = all.
        workers: Route runs driven at once [-].
    """

    agent: str
    suite: str = "smoke"
    routes: int = 0
    workers: int = 1

    @classmethod
    def from_train_config(cls, config: TrainConfig) -> CheckpointEvaluator:
        """The evaluator a run's ``eval_suite`` / ``eval_routes`` / ``eval_workers`` describe."""
        return cls(
            agent=config.agent,
            suite=config.eval_suite,
            routes=config.eval_routes,
            workers=config.eval_workers,
        )

    def __call__(self, checkpoint: Path, out: Path) -> ClosedLoopScores:
        """Evaluate ``checkpoint`` into ``out``; returns the global record's scores."""
        from pcsg_bench.envs.suites import get_suite
        from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate

        ids = [r.route_id for r in get_suite(self.suite).routes]
        config = EvalConfig(
            routes=self.suite,
            agent=self.agent,
            out=str(out),
            checkpoint=str(checkpoint),
            workers=self.workers,
            route_ids=tuple(ids[: self.routes]) if self.routes else None,
        )
        results = json.loads(evaluate(config, progress=False).read_text())
        record = results["_checkpoint"]["global_record"]
        scores = record["scores"]
        return ClosedLoopScores(
            driving_score=float(scores["score_composed"]),
            route_completion=float(scores["score_route"]),
            infraction_penalty=float(scores["score_penalty"]),
            runs=len(results["_checkpoint"]["records"]),
        )
