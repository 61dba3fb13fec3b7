"""Per-state recall of the traffic-light head on validation frames.

Most frames have no light ahead, so the plain accuracy of the light head (``val_light_accuracy``)
stays high while the head cannot tell red from green; the learning ladder's standstills at green
lights (``results/ladder/README.md``) are that case. :class:`LightRecall` counts, per state of
``TRAFFIC_LIGHT_STATES``, the frames and the frames whose state the head got right, and reports
the recall of red and of green (``val_light_red_recall``, ``val_light_green_recall``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from pcsg_bench.dataset.schema import TRAFFIC_LIGHT_STATES

__all__ = ["REPORTED_STATES", "LightRecall"]

#: The states whose recall is reported: the two the stay/go decision hangs on.
REPORTED_STATES = ("red", "green")


def _zeros() -> torch.Tensor:
    return torch.zeros(len(TRAFFIC_LIGHT_STATES), dtype=torch.long)


@dataclass
class LightRecall:
    """Frames per light state (``frames``) and those the head classified right (``hits``)."""

    frames: torch.Tensor = field(default_factory=_zeros)
    hits: torch.Tensor = field(default_factory=_zeros)

    def add(self, logits: torch.Tensor, labels: torch.Tensor) -> None:
        """Count a batch: ``logits`` (B, states), ``labels`` (B,) state indices."""
        labels = labels.long()
        right = labels[logits.argmax(1) == labels]
        k = len(TRAFFIC_LIGHT_STATES)
        self.frames += torch.bincount(labels, minlength=k).cpu()
        self.hits += torch.bincount(right, minlength=k).cpu()

    @classmethod
    def merged(cls, parts: list[LightRecall]) -> LightRecall:
        """The counts of several ranks added."""
        return cls(sum(p.frames for p in parts), sum(p.hits for p in parts))

    def accuracy(self) -> float | None:
        """Share of all frames classified right; None without frames."""
        n = int(self.frames.sum())
        return int(self.hits.sum()) / n if n else None

    def metrics(self, prefix: str) -> dict[str, float | None]:
        """``{prefix}_light_red_recall``, ``…_green_recall``: None where no frame had that state."""
        out = {}
        for state in REPORTED_STATES:
            i = TRAFFIC_LIGHT_STATES.index(state)
            n = int(self.frames[i])
            out[f"{prefix}_light_{state}_recall"] = int(self.hits[i]) / n if n else None
        return out
