"""LB1.0 scores of one driven episode, for the RL evaluation during training."""

from __future__ import annotations

from pcsg_bench.leaderboard.records import record_from_episode
from pcsg_bench.rollout import EpisodeResult

__all__ = ["episode_scores"]


def episode_scores(result: EpisodeResult, suite: str) -> dict[str, float]:
    """``driving_score``, ``route_completion`` [%] and ``infraction_penalty`` of one episode.

    Scored as the evaluator scores a route (:func:`~pcsg_bench.leaderboard.records.record_from_episode`).
    """
    scores = record_from_episode(result, index=0, seed=0, suite=suite, agent="sb3").scores
    return {
        "driving_score": scores.score_composed,
        "route_completion": scores.score_route,
        "infraction_penalty": scores.score_penalty,
    }
