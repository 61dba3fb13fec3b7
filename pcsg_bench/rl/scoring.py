"""LB1.0 scores of one driven episode, for the RL evaluation during training."""

from __future__ import annotations

from pcsg_bench.core.events import RouteStatus
from pcsg_bench.leaderboard.metrics import route_scores
from pcsg_bench.rollout import EpisodeResult

__all__ = ["episode_scores"]


def episode_scores(result: EpisodeResult) -> dict[str, float]:
    """``driving_score``, ``route_completion`` [%] and ``infraction_penalty`` of one episode.

    The same rules as the evaluator's route records (:func:`~pcsg_bench.leaderboard.metrics.route_scores`):
    an agent error fails the route; the off-road share counts only when off-road metres exist.
    """
    s = result.summary
    offroad = s["outside_route_lanes_pct"] if s["outside_route_lanes_m"] > 0 else 0.0
    completed = s["status"] == RouteStatus.COMPLETED and result.error is None
    scores = route_scores(s["route_completion"], s["infractions"], offroad, completed)
    return {
        "driving_score": scores["score_composed"],
        "route_completion": scores["score_route"],
        "infraction_penalty": scores["score_penalty"],
    }
