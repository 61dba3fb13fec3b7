"""``pcsg-bench``: the command-line interface (a thin layer over the library).

Every sub-command prints examples with ``--help``. Errors in the user's input (unknown names,
bad values, missing files) are reported in one line and exit with status 2.

One module per command group adds its sub-commands (``register``) and holds their handlers:
:mod:`~pcsg_bench.cli.routes`, :mod:`~pcsg_bench.cli.drive`, :mod:`~pcsg_bench.cli.suite`,
:mod:`~pcsg_bench.cli.evaluate` (with ``leaderboard``), :mod:`~pcsg_bench.cli.collect`,
:mod:`~pcsg_bench.cli.train`, :mod:`~pcsg_bench.cli.render`, :mod:`~pcsg_bench.cli.dataset`.
Commands with a config dataclass (``collect``, ``evaluate``, ``train``) take their flags from it
(:mod:`~pcsg_bench.cli.config_flags`), so every default lives in the dataclass.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

# Before the command modules: one of their imports may load pygame, which greets on import.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pcsg_bench.cli import (
    collect,
    dataset,
    drive,
    evaluate,
    render,
    routes,
    suite,
    train,
)
from pcsg_bench.cli.common import CLIError, examples, formatter

__all__ = ["CLIError", "build_parser", "main"]

#: The command groups, in the order ``pcsg-bench --help`` lists them.
COMMAND_GROUPS = (routes, drive, suite, evaluate, collect, train, render, dataset)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="pcsg-bench",
        description="Headless, CPU-fast closed-loop urban driving benchmark with CARLA leaderboard metrics.",
        formatter_class=formatter,
        epilog=examples(
            "pcsg-bench routes list",
            "pcsg-bench evaluate --routes town05-long-like --agent expert --seeds 1 --out runs/expert",
            "pcsg-bench collect --suite training --episodes 20 --out data/small --sensors small",
            "pcsg-bench drive --suite smoke --agent route_follower",
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json",
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for group in COMMAND_GROUPS:
        group.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pcsg-bench`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], None] = args.func
    try:
        func(args)
    except (CLIError, ValueError, FileNotFoundError) as exc:
        if os.environ.get("PCSG_BENCH_DEBUG"):
            raise
        print(f"pcsg-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0
