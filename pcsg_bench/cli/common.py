"""What every sub-command shares: the user-error type, the help layout, checked argument types."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

from pcsg_bench.cli.logs import add_verbosity_flags

__all__ = [
    "MAX_SEED",
    "CLIError",
    "add_command",
    "add_group",
    "examples",
    "formatter",
    "non_negative_int",
    "positive_int",
    "seed_int",
]

#: The largest seed a flag accepts: collection seeds are multiplied into 64-bit episode seeds.
MAX_SEED = 2**31 - 1


class CLIError(Exception):
    """A user error: printed without a traceback, exit status 2."""


def formatter(prog: str) -> argparse.HelpFormatter:
    """Help layout: descriptions and examples as written, options in a 32-column gutter."""
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)


def examples(*lines: str) -> str:
    """The ``examples:`` epilog of a command's ``--help``."""
    return "examples:\n" + "\n".join(f"  {line}" for line in lines)


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    help: str,
    example_lines: Sequence[str],
    func: Callable[[argparse.Namespace], None] | None = None,
    description: str | None = None,
) -> argparse.ArgumentParser:
    """Add sub-command ``name`` with its help, examples and (for a leaf command) handler."""
    parser = sub.add_parser(
        name,
        help=help,
        formatter_class=formatter,
        description=description,
        epilog=examples(*example_lines),
    )
    if func is not None:
        parser.set_defaults(func=func)
        # SUPPRESS: the namespace holds ``debug`` only when given (here or before the command).
        parser.add_argument(
            "--debug",
            action="store_true",
            default=argparse.SUPPRESS,
            help="show the traceback of an error (also: PCSG_BENCH_DEBUG=1)",
        )
        add_verbosity_flags(parser)
    return parser


def add_group(
    sub: argparse._SubParsersAction, name: str, help: str, example_lines: Sequence[str]
) -> argparse._SubParsersAction:
    """Add command group ``name`` (``routes``, ``suite``, ...): the sub-parsers of its actions."""
    group = add_command(sub, name, help, example_lines)
    return group.add_subparsers(dest=f"{name}_command", metavar="ACTION", required=True)


def positive_int(text: str) -> int:
    """An argparse type: an integer > 0."""
    return _int_in(text, 1, None, "a positive integer")


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _int_in(text, 0, None, "an integer >= 0")


def seed_int(text: str) -> int:
    """An argparse type: a seed, an integer in [0, :data:`MAX_SEED`]."""
    return _int_in(text, 0, MAX_SEED, f"a seed (an integer in [0, {MAX_SEED}])")


def _int_in(text: str, low: int, high: int | None, what: str) -> int:
    """``text`` as an integer in [low, high] (no upper bound for None), else an argparse error."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
    return value
