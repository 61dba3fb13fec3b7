"""An SB3 logger output that writes one ``logging`` line per dump (``--quiet`` silences it).

SB3's ``HumanOutputFormat`` prints a box table to stdout on every rollout, which fights the
progress bar and ignores the project's ``--quiet/--verbose`` switch.
"""

from __future__ import annotations

import logging
from typing import Any

from stable_baselines3.common.logger import KVWriter

__all__ = ["LoggingOutputFormat"]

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
