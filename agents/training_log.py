"""TensorBoard event files of a training run, beside ``metrics.jsonl``.

Every numeric value of an epoch's record is written as a scalar at step = epoch:
``train_loss`` → ``train/loss``, ``val_waypoint_l1`` → ``val/waypoint_l1``, ``eval_driving_score``
→ ``eval/driving_score``, other keys under
``epoch/`` (``epoch/lr``, ``epoch/train_samples_per_s`` stays ``train/samples_per_s``). A resumed
run opens a new event file in the same folder and continues at its next epoch; TensorBoard
shows both files as one run. ``tensorboard --logdir RUN/tb``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["TENSORBOARD_DIR", "TensorBoardLog", "scalar_tags"]

#: The folder of the event files inside a run directory.
TENSORBOARD_DIR = "tb"
#: Record keys that are not curves.
_NOT_SCALARS = ("epoch", "is_best")


def scalar_tags(record: Mapping[str, Any]) -> dict[str, float]:
    """The TensorBoard tag → value of every finite number in an epoch record.

    A dict of numbers (``val_terms``: the loss terms) becomes one tag per entry
    (``val/terms/seg_front``).
    """
    tags = {}
    for key, value in record.items():
        if key in _NOT_SCALARS:
            continue
        prefix, _, rest = key.partition("_")
        tag = f"{prefix}/{rest}" if prefix in ("train", "val", "eval") and rest else f"epoch/{key}"
        items = value.items() if isinstance(value, Mapping) else [(None, value)]
        for sub, v in items:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                continue
            tags[tag if sub is None else f"{tag}/{sub}"] = float(v)
    return tags


class TensorBoardLog:
    """An open TensorBoard writer of one run (``with TensorBoardLog(run) as tb: tb.add(record)``)."""

    def __init__(self, run: str | Path) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(log_dir=str(Path(run) / TENSORBOARD_DIR))

    def add(self, record: Mapping[str, Any]) -> None:
        """Write the scalars of one finished epoch and flush them to disk."""
        for tag, value in scalar_tags(record).items():
            self.writer.add_scalar(tag, value, global_step=int(record["epoch"]))
        self.writer.flush()

    def close(self) -> None:
        """Close the event file."""
        self.writer.close()

    def __enter__(self) -> TensorBoardLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
