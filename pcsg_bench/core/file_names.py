"""Safe file names for names that come from file content (agent names, route ids).

An agent name or route id read from a results file or a suite file is data, not a path: put
into a file name unchanged, ``../../x`` writes outside the output folder and ``module:Class``
puts a colon in the name (invalid on Windows, awkward everywhere). :func:`safe_file_name` keeps
a name that is already safe unchanged and otherwise turns it into a readable slug plus a short
hash of the original, so distinct names stay distinct.
"""

from __future__ import annotations

import hashlib
import re

#: Characters kept in a file name; every run of others becomes one ``-``.
_UNSAFE_RUN = re.compile(r"[^A-Za-z0-9._-]+")

#: Longest slug kept before the hash [characters] (file systems allow 255 bytes per name).
MAX_SLUG_CHARS = 64

#: Hex digits of the SHA-256 of the original name appended to a changed slug.
HASH_CHARS = 8


def safe_file_name(name: str) -> str:
    """A file-name component for ``name``: itself when safe, else a slug plus a short hash.

    Safe means: only letters, digits, ``.``, ``_`` and ``-``, not starting with ``.`` or ``-``
    (so never ``.``, ``..``, a hidden file or an option-like name), at most
    :data:`MAX_SLUG_CHARS` characters.

    Args:
        name: Any string (an agent name, a route id).

    Returns:
        A non-empty name without path separators; equal inputs give equal outputs, and two
        different inputs give different outputs unless their hashes collide.
    """
    slug = _UNSAFE_RUN.sub("-", name).lstrip(".-")[:MAX_SLUG_CHARS].rstrip(".-")
    if slug == name and name:
        return name
    digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:HASH_CHARS]
    return f"{slug}-{digest}" if slug else digest
