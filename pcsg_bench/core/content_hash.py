"""A content hash of a file or folder (e.g. a checkpoint), recorded so that resumes can compare."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["content_hash"]

CHUNK_BYTES = 1 << 20  # read files in 1 MiB pieces (checkpoints can be large)


def content_hash(path: str | os.PathLike[str]) -> str:
    """``sha256:<hex>`` of a file's bytes, or of a folder's files (relative names and bytes).

    Files of a folder are taken in sorted order of their relative POSIX names, so the hash does
    not depend on the folder's location or on directory listing order.

    Raises:
        FileNotFoundError: ``path`` does not exist.
    """
    root = Path(path)
    if not root.exists():
        raise FileNotFoundError(f"{root} does not exist")
    files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
    digest = hashlib.sha256()
    for f in files:
        name = f.name if f == root else f.relative_to(root).as_posix()
        # Name and size first: no two different folders feed the same byte stream.
        digest.update(f"{name}\0{f.stat().st_size}\0".encode())
        with open(f, "rb") as fh:
            while chunk := fh.read(CHUNK_BYTES):
                digest.update(chunk)
    return f"sha256:{digest.hexdigest()}"
