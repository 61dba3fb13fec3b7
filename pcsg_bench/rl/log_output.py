"""SB3 logger outputs of ``rl train``: one ``logging`` line per dump, and an appending JSON-lines file.

SB3's ``HumanOutputFormat`` prints a box table to stdout on every rollout, which fights the
progress bar and ignores the project's ``--quiet/--verbose`` switch; its ``JSONOutputFormat`` and
``CSVOutputFormat`` truncate their file when opened, which would erase a resumed run's history.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

from stable_baselines3.common.logger import KVWriter

__all__ = ["JsonLinesOutputFormat", "LoggingOutputFormat"]

#: The keys the line shows, in order, when present.
SHOWN = (
    "time/total_timesteps",
    "rollout/ep_rew_mean",
    "rollout/ep_route_completion_mean",
    "eval/driving_score",
    "eval/route_completion",
    "time/fps",
)


class LoggingOutputFormat(KVWriter):
    """Write the main values of each dump as one INFO line of ``logger``."""

    def __init__(self, logger: logging.Logger) -> None:
        self.logger = logger

    def write(
        self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0
    ) -> None:
        parts = [
            f"{key.split('/')[-1]} {value:.4g}"
            if isinstance(value, float)
            else f"{key.split('/')[-1]} {value}"
            for key in SHOWN
            if (value := key_values.get(key)) is not None
        ]
        if parts:
            self.logger.info("step %d: %s", step, ", ".join(parts))

    def close(self) -> None:
        """Nothing to release (the logging handlers belong to the application)."""


class JsonLinesOutputFormat(KVWriter):
    """Append one JSON object per dump to ``path`` (``metrics.jsonl``), flushed at once.

    Non-finite numbers become ``null`` (JSON has no NaN); values that are not numbers or strings
    (SB3 logs a few videos or figures when asked) are left out.
    """

    def __init__(self, path: str | Path) -> None:
        self.file = open(path, "a")  # kept open for the run; close() closes it

    def write(
        self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0
    ) -> None:
        record: dict[str, Any] = {}
        for key, value in key_values.items():
            if hasattr(value, "item"):  # numpy / torch scalars
                value = value.item()
            if isinstance(value, float) and not math.isfinite(value):
                value = None
            if value is None or isinstance(value, int | float | str):
                record[key] = value
        self.file.write(json.dumps(record, sort_keys=True) + "\n")
        self.file.flush()

    def close(self) -> None:
        """Close the file."""
        self.file.close()
