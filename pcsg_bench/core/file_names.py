"""Safe file names for names that come from file content or users (agent names, labels, route ids).

An agent name, run label or route id read from a results file, a suite file or the command line
is data, not a path: put into a file name unchanged, ``../../x`` writes outside the output folder and ``module:Class``
puts a colon in the name (invalid on Windows, awkward everywhere). :func:`safe_file_name` keeps
a name that is already safe unchanged and otherwise turns it into a readable slug plus a short
hash of the original, so distinct names stay distinct. :func:`safe_id_file_name` does the same
for identifiers whose ``/`` separates a namespace (route ids such as ``town05-short-like/0003``),
keeping them readable. Every file name derived from such a name goes through one of the two.
"""

from __future__ import annotations

import hashlib
import re

__all__ = ["HASH_CHARS", "MAX_SLUG_CHARS", "safe_file_name", "safe_id_file_name"]

#: Characters kept in a file name; every run of others becomes one ``-``. ``@`` (of default run
#: labels, ``pcsg@best``) is not kept: shells, URLs and some sync tools treat it specially, so
#: ``pcsg@best`` becomes ``pcsg-best-<hash>``.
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


def safe_id_file_name(identifier: str) -> str:
    """:func:`safe_file_name` of ``identifier`` with each ``/`` turned into ``_`` first.

    ``town05-short-like/0003`` gives ``town05-short-like_0003`` (unchanged otherwise); an id
    that is still unsafe (``../../x``) gets the slug and hash of :func:`safe_file_name`.
    """
    return safe_file_name(identifier.replace("/", "_"))
