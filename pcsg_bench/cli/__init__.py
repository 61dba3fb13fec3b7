"""``pcsg-bench``: the command-line interface (a thin layer over the library).

Every sub-command prints examples with ``--help``. Errors in the user's input (unknown names,
bad values, bad combinations, missing, corrupt or unwritable files) are reported in one line and
exit with status 2 (:mod:`~pcsg_bench.cli.errors`); ``--debug`` shows the traceback.

One module per command group adds its sub-commands (``register``) and holds their handlers:
:mod:`~pcsg_bench.cli.routes`, :mod:`~pcsg_bench.cli.drive`, :mod:`~pcsg_bench.cli.suite`,
:mod:`~pcsg_bench.cli.evaluate` (with ``leaderboard``), :mod:`~pcsg_bench.cli.collect`,
:mod:`~pcsg_bench.cli.train`, :mod:`~pcsg_bench.cli.dagger`, :mod:`~pcsg_bench.cli.rl`, :mod:`~pcsg_bench.cli.render`, :mod:`~pcsg_bench.cli.dataset`.
Commands with a config dataclass (``collect``, ``evaluate``, ``train``) take their flags from it
(:mod:`~pcsg_bench.cli.config_flags`), so every default lives in the dataclass.
"""

from __future__ import annotations

import argparse
import logging
import os
from collections.abc import Callable, Sequence

# Before the command modules: one of their imports may load pygame, which greets on import.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from tqdm.contrib.logging import logging_redirect_tqdm

from pcsg_bench.cli import (
    collect,
    dagger,
    dataset,
    drive,
    evaluate,
    render,
    reproduce,
    rl,
    routes,
    suite,
    train,
)
from pcsg_bench.cli.common import CLIError, examples, formatter
from pcsg_bench.cli.errors import OneLineParser, run_handler
from pcsg_bench.cli.logs import (
    ROOT_LOGGER,
    add_verbosity_flags,
    configure_logging,
    is_quiet,
    log_level,
)
from pcsg_bench.cli.paths import new_folders, remove_empty

__all__ = ["CLIError", "build_parser", "command_name", "main"]

#: The command groups, in the order ``pcsg-bench --help`` lists them.
COMMAND_GROUPS = (
    routes,
    drive,
    suite,
    evaluate,
    collect,
    train,
    dagger,
    reproduce,
    rl,
    render,
    dataset,
)
#: Flags that name outputs: a folder they create is removed again if the command fails early.
OUTPUT_FLAGS = ("out", "video")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = OneLineParser(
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
    parser.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an error (also: PCSG_BENCH_DEBUG=1)",
    )
    add_verbosity_flags(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for group in COMMAND_GROUPS:
        group.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pcsg-bench`` console script: its exit status.

    A parse error exits (``SystemExit(2)``) after one line on stderr, ``--help`` exits 0.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], None] = args.func
    outputs = [v for name in OUTPUT_FLAGS if isinstance(v := getattr(args, name, None), str) and v]
    created = new_folders(outputs)
    configure_logging(log_level(args))
    if is_quiet(args) and hasattr(args, "progress"):
        args.progress = False  # train / rl train: --quiet implies --no-progress
    with logging_redirect_tqdm(loggers=[logging.getLogger(ROOT_LOGGER)]):
        status = run_handler(func, args, command_name(args))
    if status:
        remove_empty(created)
    return status


def command_name(args: argparse.Namespace) -> str:
    """The command as messages name it: ``evaluate``, ``suite generate``."""
    action = getattr(args, f"{args.command}_command", None)
    return args.command if action is None else f"{args.command} {action}"
