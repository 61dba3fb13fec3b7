"""Atomic file writes: a temporary file in the target's folder, fsync, rename, fsync the folder.

A reader (or a process that resumes after a crash) sees either the old file or the complete new
one, never a partial file, and once a write returns the rename is on disk (the folder is
fsync'ed too). On any exception the temporary file is removed and the previous content of the
target (if any) is left untouched.

Files are created like :func:`open` creates them, mode ``0o666`` less the umask (``0644`` under
the usual umask 022), not with :func:`tempfile.mkstemp`'s private ``0600``: results, checkpoints,
suite files and datasets are meant to be read by others.

Temporary files are named ``.<name>.<token>.tmp`` (:func:`temp_path`). The token is a fresh random
id per write unless the caller passes one: the dataset writer passes its process's token, so that
a writer can tell a live writer's temporaries from those a crashed one left behind (see
:mod:`pcsg_bench.dataset.storage`).
"""

from __future__ import annotations

import json
import os
import re
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_create",
    "atomic_write",
    "atomic_write_bytes",
    "fsync_dir",
    "new_token",
    "temp_path",
    "temp_token",
    "write_json_atomic",
]

FILE_MODE = 0o666
"""Permission bits a new file is created with, before the umask (as :func:`open` does)."""

# O_EXCL: a temporary name is never shared, even by two writes with the same token racing.
# O_BINARY (Windows only): no newline translation below Python's own text layer.
_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)

_TOKEN_RE = re.compile(r"[0-9a-f]{32}")


def new_token() -> str:
    """A fresh random token (32 hex digits) naming temporary files."""
    return uuid.uuid4().hex


def temp_path(final: Path, token: str) -> Path:
    """Temporary sibling of ``final`` owned by the writer with ``token``."""
    return final.parent / f".{final.name}.{token}.tmp"


def temp_token(name: str) -> str | None:
    """Owner token of a temporary file name (see :func:`temp_path`), or None if it is not one."""
    if not (name.startswith(".") and name.endswith(".tmp")):
        return None
    parts = name.split(".")
    # "", <final name parts...>, token, "tmp"
    if len(parts) < 4 or not _TOKEN_RE.fullmatch(parts[-2]):
        return None
    return parts[-2]


def fsync_dir(path: Path) -> None:
    """Flush a directory entry change (a rename) to disk, where the platform allows it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. Windows cannot open directories
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some filesystems refuse fsync on directories
        pass
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _write_temp(tmp: Path, write: Callable[[IO], None], mode: str) -> None:
    """Create ``tmp`` (it must not exist), fill it with ``write(file)`` and fsync it.

    Raises:
        FileExistsError: when ``tmp`` exists (it is then someone else's and left alone).
    """
    fd = os.open(tmp, _CREATE_FLAGS, FILE_MODE)
    try:
        with os.fdopen(fd, mode, **({"encoding": "utf-8"} if "b" not in mode else {})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        _remove(tmp)
        raise


def atomic_write(
    path: str | os.PathLike[str],
    write: Callable[[IO], None],
    mode: str = "wb",
    *,
    token: str | None = None,
) -> Path:
    """Write ``path`` atomically with ``write(file)`` (``mode`` ``"wb"`` or ``"w"``, UTF-8).

    The parent folder is created. On any exception the temporary file is removed and the
    previous content of ``path`` (if any) is left untouched.

    Args:
        path: destination; replaced atomically if it exists.
        write: writes the content to the open file it is given.
        mode: ``"wb"`` (binary) or ``"w"`` (text, UTF-8).
        token: owner token of the temporary file (see :func:`temp_path`); a fresh one if None.

    Returns:
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(path, new_token() if token is None else token)
    _write_temp(tmp, write, mode)
    try:
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    fsync_dir(path.parent)
    return path


def atomic_create(path: str | os.PathLike[str], data: bytes, token: str | None = None) -> bool:
    """Create ``path`` with ``data`` atomically unless it exists (then leave it untouched).

    The content is written and fsync'ed under a temporary name, then hard-linked to the final
    name, which fails if another process created it first; so readers never see a partial file
    and two concurrent creators cannot overwrite each other.

    Args:
        path: the file to create.
        data: its content.
        token: owner token of the temporary file (see :func:`temp_path`); a fresh one if None.

    Returns:
        True if this call created the file, False if it already existed.
    """
    path = Path(path)
    tmp = temp_path(path, new_token() if token is None else token)
    _write_temp(tmp, lambda f: f.write(data), "wb")
    try:
        try:
            os.link(tmp, path)
        except FileExistsError:
            return False
        except OSError:  # pragma: no cover - filesystems without hard links
            if path.exists():
                return False
            os.replace(tmp, path)
        fsync_dir(path.parent)
        return True
    finally:
        _remove(tmp)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write bytes to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(data), "wb")


def write_json_atomic(path: str | os.PathLike[str], data: Any, indent: int = 4) -> Path:
    """Write ``data`` as sorted-key JSON to ``path`` atomically.

    Raises:
        ValueError: When ``data`` holds NaN/inf or non-JSON types (checked before any file is
            created).
    """
    text = json.dumps(data, indent=indent, sort_keys=True, allow_nan=False) + "\n"
    return atomic_write(path, lambda f: f.write(text), "w")
