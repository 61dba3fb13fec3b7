"""Logging of the command line: one handler on stderr, ``--quiet`` / ``--verbose``.

A command's results (tables, listings, the paths it wrote) go to stdout with ``print``, so they
can be piped; what happens on the way (per-epoch summaries, evaluations during RL training,
hints, warnings) is logged by the library's ``pcsg_bench.*`` loggers and shown on stderr here:
INFO and above by default, WARNING and above with ``--quiet``, DEBUG with ``--verbose``. Log lines
are routed through tqdm while a command runs, so they print above the progress bars.
"""

from __future__ import annotations

import argparse
import logging
import sys

__all__ = ["ROOT_LOGGER", "add_verbosity_flags", "configure_logging", "is_quiet", "log_level"]

#: The logger every library module's ``logging.getLogger(__name__)`` descends from.
ROOT_LOGGER = "pcsg_bench"


class _Formatter(logging.Formatter):
    """INFO lines bare (they read like the command's own output), others with their level."""

    def format(self, record: logging.LogRecord) -> str:
        message = super().format(record)
        return (
            message if record.levelno == logging.INFO else f"{record.levelname.lower()}: {message}"
        )


def add_verbosity_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``-q/--quiet`` and ``-v/--verbose`` (allowed before or after the command name)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="no progress bars, and log only warnings and errors",
    )
    group.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="also log debug details",
    )


def is_quiet(args: argparse.Namespace) -> bool:
    """Whether ``--quiet`` was given (it also turns progress bars off)."""
    return bool(getattr(args, "quiet", False))


def log_level(args: argparse.Namespace) -> int:
    """The logging level the flags ask for."""
    if is_quiet(args):
        return logging.WARNING
    if getattr(args, "verbose", False):
        return logging.DEBUG
    return logging.INFO


class _StderrHandler(logging.StreamHandler):
    """A stream handler on whatever ``sys.stderr`` is at each record (a caller, or pytest, may
    redirect it after the first command configured logging)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # the stream is always the current sys.stderr
        pass


def configure_logging(level: int) -> logging.Logger:
    """Send ``pcsg_bench.*`` records at ``level`` and above to stderr (once per process)."""
    logger = logging.getLogger(ROOT_LOGGER)
    logger.setLevel(level)
    if not any(getattr(h, "_pcsg_cli", False) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(_Formatter("%(message)s"))
        handler._pcsg_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
        # The application owns the output: nothing is printed twice by a root handler.
        logger.propagate = False
    return logger
