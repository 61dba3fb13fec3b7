"""Atomic file writes: a temporary file in the target's folder, fsync, then ``os.replace``.

A reader (or a process that resumes after a crash) sees either the old file or the complete new
one, never a partial file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_write_bytes", "write_json_atomic"]


def atomic_write(
    path: str | os.PathLike[str], write: Callable[[IO], None], mode: str = "wb"
) -> Path:
    """Write ``path`` atomically with ``write(file)`` (``mode`` ``"wb"`` or ``"w"``).

    The parent folder is created. On any exception the temporary file is removed and the
    previous content of ``path`` (if any) is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **({"encoding": "utf-8"} if "b" not in mode else {})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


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
