"""Exclusive locks on output folders: one writer per ``--out`` of evaluate, collect and train.

:func:`output_lock` takes an OS lock (:mod:`filelock`, ``flock`` on POSIX) on the file
:data:`LOCK_FILENAME` inside the folder without waiting: a second writer fails at once with
:class:`OutputLockedError`, naming the folder and, when it is known, the process holding it. The
lock is released on any exit of the ``with`` block, exceptions included, and the operating system
releases it when the holder dies (even by ``kill -9``), so a lock file left behind never blocks
the next run. The holder's pid and command are written to :data:`OWNER_FILENAME` (a separate
file: a contender opening the lock file must not be able to erase them).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from pcsg_bench.core.atomic import atomic_write_bytes

__all__ = ["LOCK_FILENAME", "LOCK_FILES", "OWNER_FILENAME", "OutputLockedError", "output_lock"]

LOCK_FILENAME = ".pcsg-bench.lock"
"""The lock file inside a locked output folder."""

OWNER_FILENAME = ".pcsg-bench.lock.owner"
"""JSON ``{"pid": ..., "command": ...}`` of the process holding the lock (removed on release)."""

LOCK_FILES = (LOCK_FILENAME, OWNER_FILENAME)
"""The files :func:`output_lock` puts into a folder (not part of its content)."""


class OutputLockedError(OSError):
    """Another process (or another run in this one) is writing into the output folder."""


def _holder(folder: Path) -> str:
    """``"process 123 (pcsg-bench evaluate ...)"``, or ``"another process"`` when unknown."""
    try:
        owner = json.loads((folder / OWNER_FILENAME).read_text(encoding="utf-8"))
        return f"process {int(owner['pid'])} ({owner['command']})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


def _remove_if_only_lock(folder: Path) -> None:
    """Remove a folder this lock created when nothing but the lock files went into it."""
    try:
        if {p.name for p in folder.iterdir()} <= set(LOCK_FILES):
            for name in LOCK_FILES:
                (folder / name).unlink(missing_ok=True)
            folder.rmdir()
    except OSError:  # somebody else's file appeared meanwhile: leave the folder
        pass


@contextmanager
def output_lock(folder: str | os.PathLike[str], what: str) -> Iterator[Path]:
    """Hold the exclusive lock of ``folder`` (created if missing) for the ``with`` block.

    A folder created here that holds only the lock files at the end is removed again, so an
    early error leaves nothing half-made behind.

    Args:
        folder: The output folder.
        what: What writes into it, for the message (``"evaluation"``, ``"collection"``...).

    Yields:
        The folder.

    Raises:
        OutputLockedError: The folder is locked by another writer (fails at once, no waiting).
        OSError: The folder cannot be created (a file is in the way, no permission...).
    """
    path = Path(folder)
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    lock = FileLock(path / LOCK_FILENAME, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise OutputLockedError(
            f"{path} is in use: {_holder(path)} is writing into it; wait for it to finish, or "
            f"choose another output folder for this {what}"
        ) from None
    try:
        owner = {"pid": os.getpid(), "command": " ".join(sys.argv)[:200] or what}
        # Atomic: a second run that sees the file reads the whole holder, never an empty file.
        atomic_write_bytes(path / OWNER_FILENAME, json.dumps(owner).encode("utf-8"))
        yield path
    finally:
        (path / OWNER_FILENAME).unlink(missing_ok=True)
        lock.release()
        if created:
            _remove_if_only_lock(path)
