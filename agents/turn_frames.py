"""Turning and moving-off frames: their share of the waypoint loss, and the turns' validation error.

A frame is *turning* when its expert waypoint at +2 s (the last label) lies more than
``threshold`` metres to the side (``|y| > 1.5 m`` by default, ``TrainConfig.turn_threshold``).
They are about a tenth of the expert's frames, so a plain mean L1 lets a model under-predict every
turn: the shipped P-CSG of benchmark version 2 predicted |y(2 s)| = 1.40 m where the labels had
2.57 m, and in closed loop it left the road in the turns (``docs/agents.md`` §Turns).

A frame is *moving off* when the ego stands (its measured speed is below the controller's
``standstill_speed``) and its label waypoints would make the controller go (their desired speed
‖w1 − w0‖ / dt is at least its ``brake_speed``). Of the expert's standing frames only a third are
(1,299 of 4,029 in 30 K frames of ``training-scenarios``): a standing ego mostly goes on standing.
A learner that stands where the expert would go (at a green light, behind a car that has left) is
then pulled to "stand" by the L1's median, or to the stay/go average whose first step gives the
controller exactly its brake threshold (``results/ladder`` rung 3: 30 of 30 runs end blocked).
Weighing those frames more is the class balance of that decision (``TrainConfig.start_weight``).

* :func:`waypoint_weights`: a per-frame weight for the L1 loss (``turn_weight`` on turning frames,
  ``start_weight`` on moving-off frames, the product on both, 1 elsewhere, scaled to mean 1 over
  the global batch), which the losses read as the :data:`WAYPOINT_WEIGHT` entry of the batch;
* :class:`TurnL1`: the mean L1 over turning frames and over the others, the validation metric
  ``val_waypoint_l1_turn`` / ``val_waypoint_l1_straight`` of ``metrics.jsonl``;
* :class:`StandingDecisions`: on the standing frames, how often the predicted waypoints make the
  controller decide as the label's do — ``val_start_recall`` on the moving-off frames (go),
  ``val_stay_recall`` on the others (stay): the offline view of a learner left standing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pcsg_bench.agents.controller import ControllerConfig
from pcsg_bench.agents.pcsg.loss import WAYPOINT_WEIGHT

__all__ = [
    "WAYPOINT_WEIGHT",
    "StandingDecisions",
    "TurnL1",
    "moving_off",
    "turning",
    "waypoint_weights",
]


def turning(waypoints: torch.Tensor, threshold: float) -> torch.Tensor:
    """Bool (B,): the frames whose last label waypoint lies more than ``threshold`` m sideways.

    Args:
        waypoints: (B, T, 2) label waypoints [m], ego frame (y left).
        threshold: Lateral offset of the last waypoint above which a frame turns [m].
    """
    return waypoints[:, -1, 1].abs() > threshold


def moving_off(
    waypoints: torch.Tensor, speed: torch.Tensor, controller: ControllerConfig | None = None
) -> torch.Tensor:
    """Bool (B,): the frames where the ego stands and its label waypoints make the controller go.

    Args:
        waypoints: (B, T, 2) label waypoints [m], ego frame.
        speed: (B,) measured ego speed [m/s].
        controller: The controller whose ``standstill_speed``, ``brake_speed`` and
            ``waypoint_dt`` define standing and going (None = the default controller's).
    """
    c = controller or ControllerConfig()
    return (speed < c.standstill_speed) & _goes(waypoints, c)


def _goes(waypoints: torch.Tensor, c: ControllerConfig) -> torch.Tensor:
    """Bool (B,): the waypoints' desired speed ‖w1 − w0‖ / dt is not below the brake threshold."""
    desired = torch.linalg.vector_norm(waypoints[:, 1] - waypoints[:, 0], dim=-1) / c.waypoint_dt
    return desired >= c.brake_speed


def waypoint_weights(
    waypoints: torch.Tensor,
    threshold: float,
    turn_weight: float,
    total: Callable[[torch.Tensor], torch.Tensor] | None = None,
    speed: torch.Tensor | None = None,
    start_weight: float = 1.0,
) -> torch.Tensor:
    """Float (B,): ``turn_weight`` on turning frames, ``start_weight`` on moving-off frames (the
    product on frames that are both), 1 on the others, scaled to mean 1.

    The loss then averages ``q_i · e_i`` — the weighted mean of the frames' errors. Under DDP the
    mean weight must be the global batch's, not each rank's share's, for the run to equal one
    process: ``total`` sums a tensor over the ranks (:meth:`Ranks.sum`; None = one process).
    ``speed`` (B,) [m/s] is needed when ``start_weight`` is not 1.
    """
    ones = torch.ones(waypoints.shape[0], dtype=torch.float32, device=waypoints.device)
    q = torch.where(turning(waypoints, threshold), ones * float(turn_weight), ones)
    if start_weight != 1.0:
        if speed is None:
            raise ValueError("waypoint_weights: a start_weight needs the frames' speed")
        q = torch.where(moving_off(waypoints, speed.to(q.device)), q * float(start_weight), q)
    sums = torch.stack([q.sum(), ones.sum()])
    if total is not None:
        sums = total(sums)
    return q * (sums[1] / sums[0].clamp_min(1e-12))


@dataclass
class TurnL1:
    """Running sums of the per-frame mean L1, split into turning and straight frames.

    Attributes:
        threshold: See :func:`turning` [m].
        turn_sum: Sum of the turning frames' mean absolute errors [m].
        turn_n: Turning frames seen [-].
        straight_sum: Sum of the other frames' mean absolute errors [m].
        straight_n: Other frames seen [-].
    """

    threshold: float
    turn_sum: float = 0.0
    turn_n: int = 0
    straight_sum: float = 0.0
    straight_n: int = 0

    def add(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        """Add a batch of (B, T, 2) predictions and labels [m]."""
        err = (pred.detach().float() - target.float()).abs().mean(dim=(1, 2))
        turn = turning(target, self.threshold)
        self.turn_sum += float(err[turn].sum())
        self.turn_n += int(turn.sum())
        self.straight_sum += float(err[~turn].sum())
        self.straight_n += int((~turn).sum())

    @classmethod
    def merged(cls, parts: list[TurnL1]) -> TurnL1:
        """The sums of several ranks' parts (same threshold)."""
        total = cls(parts[0].threshold)
        for p in parts:
            total.turn_sum += p.turn_sum
            total.turn_n += p.turn_n
            total.straight_sum += p.straight_sum
            total.straight_n += p.straight_n
        return total

    def metrics(self, prefix: str) -> dict[str, float | int | None]:
        """``{prefix}_waypoint_l1_turn``, ``…_straight`` (None without such frames), ``…_turn_frames``."""
        return {
            f"{prefix}_waypoint_l1_turn": self.turn_sum / self.turn_n if self.turn_n else None,
            f"{prefix}_waypoint_l1_straight": (
                self.straight_sum / self.straight_n if self.straight_n else None
            ),
            f"{prefix}_turn_frames": self.turn_n,
        }


@dataclass
class StandingDecisions:
    """Counts of the standing frames' stay/go decisions, predicted against labelled.

    A decision is the controller's (:func:`moving_off`'s thresholds): go when the waypoints'
    desired speed reaches its brake threshold.

    Attributes:
        go_n: Standing frames whose label goes (moving-off frames) [-].
        go_hit: Of those, the frames whose prediction goes too [-].
        stay_n: Standing frames whose label stays [-].
        stay_hit: Of those, the frames whose prediction stays too [-].
    """

    go_n: int = 0
    go_hit: int = 0
    stay_n: int = 0
    stay_hit: int = 0

    def add(self, pred: torch.Tensor, target: torch.Tensor, speed: torch.Tensor) -> None:
        """Add a batch: (B, T, 2) predicted and label waypoints [m], (B,) measured speed [m/s]."""
        c = ControllerConfig()
        standing = speed.to(target.device) < c.standstill_speed
        label_go, pred_go = _goes(target.float(), c), _goes(pred.detach().float(), c)
        self.go_n += int((standing & label_go).sum())
        self.go_hit += int((standing & label_go & pred_go).sum())
        self.stay_n += int((standing & ~label_go).sum())
        self.stay_hit += int((standing & ~label_go & ~pred_go).sum())

    @classmethod
    def merged(cls, parts: list[StandingDecisions]) -> StandingDecisions:
        """The sums of several ranks' parts."""
        return cls(
            *(sum(getattr(p, k) for p in parts) for k in ("go_n", "go_hit", "stay_n", "stay_hit"))
        )

    def metrics(self, prefix: str) -> dict[str, float | int | None]:
        """``{prefix}_start_recall``, ``…_stay_recall`` (None without such frames), ``…_start_frames``."""
        return {
            f"{prefix}_start_recall": self.go_hit / self.go_n if self.go_n else None,
            f"{prefix}_stay_recall": self.stay_hit / self.stay_n if self.stay_n else None,
            f"{prefix}_start_frames": self.go_n,
        }
