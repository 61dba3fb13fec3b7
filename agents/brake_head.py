"""A learned brake for road users: its label, its loss and its validation counts.

The learning ladder's runs end where the car hits another road user at a junction
(``results/ladder/README.md``, rung 4′): the waypoint head, an L1 regression, slows down late and
too little, because one frame's stay/go evidence is averaged into a desired speed that stays above
the controller's 0.4 m/s brake threshold. Later end-to-end drivers (TCP, TransFuser++, InterFuser's
safety controller) decide braking with a classifier instead. The brake head (``brake_head`` in
the model config, ``train --brake-head``) is that classifier, kept narrow: one logit on the
waypoint branch's fused features, trained with binary cross-entropy to say whether the expert
**brakes for a road user** — one of its ``vehicle`` / ``pedestrian`` hazard flags is set and its
brake is on (:func:`road_user_brake`). Red lights and stop signs stay with the light and
stop-sign heads and the waypoints: the ego's light is a few pixels of the small camera, a brake
trained on it would learn to stand at green. Driving, the agent brakes when the head's probability
exceeds ``brake_threshold`` (``docs/agents.md`` §Brake head).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F

from pcsg_bench.dataset.schema import CONTROL_COMPONENTS, HAZARDS

__all__ = ["BRAKE_LABELS", "ROAD_USER_HAZARDS", "BrakeCounts", "brake_loss", "road_user_brake"]

#: The hazard flags whose braking the head learns.
ROAD_USER_HAZARDS = ("vehicle", "pedestrian")
#: The dataset features its label is made of.
BRAKE_LABELS = ("hazards", "control")


def road_user_brake(hazards: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
    """(B,) bool: the expert brakes and one of its road-user hazard flags is set.

    Args:
        hazards: (B, 4) hazard flags (``HAZARDS`` order).
        control: (B, 3) the expert's [steer, throttle, brake].
    """
    flags = hazards[:, [HAZARDS.index(h) for h in ROAD_USER_HAZARDS]] > 0
    return flags.any(dim=1) & (control[:, CONTROL_COMPONENTS.index("brake")] > 0)


def brake_loss(logits: torch.Tensor, labels: Mapping[str, Any]) -> torch.Tensor:
    """Binary cross-entropy of the brake logits (B,) against :func:`road_user_brake`.

    Raises:
        KeyError: ``labels`` lack ``hazards`` or ``control``.
    """
    target = _targets(labels, logits.device)
    return F.binary_cross_entropy_with_logits(logits.float(), target.float())


def _targets(labels: Mapping[str, Any], device: torch.device) -> torch.Tensor:
    """:func:`road_user_brake` of a batch's labels (tensors or numpy) on ``device``."""
    missing = [k for k in BRAKE_LABELS if k not in labels]
    if missing:
        raise KeyError(f"the brake head needs labels {missing}; labels have {sorted(labels)}")
    hazards, control = (torch.as_tensor(labels[k]).to(device) for k in BRAKE_LABELS)
    return road_user_brake(hazards, control)


@dataclass
class BrakeCounts:
    """Validation counts of the brake decision at a threshold: true/false positives, misses."""

    true_pos: int = 0
    false_pos: int = 0
    false_neg: int = 0

    def add(self, logits: torch.Tensor, labels: Mapping[str, Any], threshold: float) -> None:
        """Count a batch: the head brakes where ``sigmoid(logits) > threshold``."""
        pred = torch.sigmoid(logits.float()) > threshold
        target = _targets(labels, logits.device)
        self.true_pos += int((pred & target).sum())
        self.false_pos += int((pred & ~target).sum())
        self.false_neg += int((~pred & target).sum())

    @classmethod
    def merged(cls, parts: list[BrakeCounts]) -> BrakeCounts:
        """The counts of several ranks added."""
        return cls(
            sum(p.true_pos for p in parts),
            sum(p.false_pos for p in parts),
            sum(p.false_neg for p in parts),
        )

    def metrics(self, prefix: str) -> dict[str, float | None]:
        """``{prefix}_brake_precision`` and ``…_recall``; None where they divide by zero."""
        said, wanted = self.true_pos + self.false_pos, self.true_pos + self.false_neg
        return {
            f"{prefix}_brake_precision": self.true_pos / said if said else None,
            f"{prefix}_brake_recall": self.true_pos / wanted if wanted else None,
        }
