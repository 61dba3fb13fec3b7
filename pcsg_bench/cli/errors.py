"""The CLI's error boundary: an expected failure is one line on stderr and exit status 2.

Expected failures are the user's (a bad combination of flags, a missing or corrupt file, a
folder that cannot be written) and are printed as ``pcsg-bench COMMAND: error: MESSAGE``, the
message saying what is wrong and what to do. The parser's own errors (unknown flags, bad values)
take the same one-line form. Anything else is a bug of pcsg-bench: its traceback is shown,
followed by one line saying how to report it. ``--debug`` (or ``PCSG_BENCH_DEBUG=1``) shows the
traceback of expected failures too.
"""

from __future__ import annotations

import argparse
import errno
import os
import pickle
import sys
import traceback
import zipfile
from collections.abc import Callable
from typing import NoReturn

from pcsg_bench.cli.common import CLIError

__all__ = [
    "DEBUG_ENV",
    "EXIT_USAGE",
    "OneLineParser",
    "debug_requested",
    "expected_errors",
    "run_handler",
]

#: Exit status of a user error (the argparse convention).
EXIT_USAGE = 2
#: Exit status after Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130
#: Environment variable that shows tracebacks (as ``--debug``).
DEBUG_ENV = "PCSG_BENCH_DEBUG"
#: Where a bug is reported.
REPORT_HINT = "rerun with --debug and report the traceback with the command line to the maintainers"

#: What to do about an OS error, by errno.
_OS_HINTS = {
    errno.EACCES: "choose a folder you can write",
    errno.EPERM: "choose a folder you can write",
    errno.EROFS: "choose a folder on a writable file system",
    errno.ENAMETOOLONG: "choose a shorter name",
    errno.ENOSPC: "free some disk space or choose another disk",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "give a file, not a folder",
}


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (``PROG: error: MESSAGE``), exit 2."""

    def error(self, message: str) -> NoReturn:
        """Print the error and where the help is, on one line, and exit with status 2."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def expected_errors() -> tuple[type[BaseException], ...]:
    """The exception types that are the user's problem, not a bug.

    OS errors (missing, existing, unwritable paths, names too long), bad values and combinations
    (``ValueError``, which includes corrupt JSON, undecodable text and the project's own errors;
    ``TypeError`` from a ``module:Class`` agent given arguments it does not take), Gymnasium's
    errors, corrupt archives (``.npz`` files and checkpoints) and truncated files.
    """
    import gymnasium.error

    return (
        CLIError,
        OSError,
        ValueError,
        TypeError,
        EOFError,
        zipfile.BadZipFile,
        pickle.UnpicklingError,
        gymnasium.error.Error,
    )


def debug_requested(args: argparse.Namespace | None = None) -> bool:
    """Whether tracebacks are wanted: ``--debug`` or ``PCSG_BENCH_DEBUG`` set (not ``0``)."""
    if args is not None and getattr(args, "debug", False):
        return True
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def run_handler(
    func: Callable[[argparse.Namespace], None], args: argparse.Namespace, command: str
) -> int:
    """Run a command's handler behind the boundary; its exit status.

    Args:
        func: The handler.
        args: The parsed command line.
        command: The command as shown in messages (``evaluate``, ``suite generate``).
    """
    debug = debug_requested(args)
    try:
        func(args)
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"pcsg-bench {command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except expected_errors() as exc:
        if debug:
            raise
        print(f"pcsg-bench {command}: error: {describe(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except Exception:
        traceback.print_exc()
        print(f"pcsg-bench {command}: internal error (a bug): {REPORT_HINT}", file=sys.stderr)
        return 1
    return 0


def describe(exc: BaseException) -> str:
    """One line for an expected failure: its message, with the file an OS error names."""
    if isinstance(exc, OSError) and exc.strerror:
        where = f": {exc.filename}" if exc.filename is not None else ""
        text = f"{exc.strerror}{where}"
        hint = _OS_HINTS.get(exc.errno)
        if hint:
            text += f" ({hint})"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())  # one line, whatever the message held
