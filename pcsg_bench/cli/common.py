"""What every sub-command shares: the user-error type, the help layout, checked argument types."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

__all__ = ["CLIError", "add_command", "add_group", "examples", "formatter", "positive_int"]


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
    return parser


def add_group(
    sub: argparse._SubParsersAction, name: str, help: str, example_lines: Sequence[str]
) -> argparse._SubParsersAction:
    """Add command group ``name`` (``routes``, ``suite``, ...): the sub-parsers of its actions."""
    group = add_command(sub, name, help, example_lines)
    return group.add_subparsers(dest=f"{name}_command", metavar="ACTION", required=True)


def positive_int(text: str) -> int:
    """An argparse type: an integer > 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value
