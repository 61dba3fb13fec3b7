"""One behaviour for ``--resume`` where there is nothing to resume: start fresh, and say so.

Every command that resumes (``collect``, ``train``, ``evaluate``, ``rl train``, ``dagger``)
treats ``--resume`` on a missing or empty output folder (or one that a killed run left before
its first resumable piece) the same way: it starts a new run there and logs
:func:`note_nothing_to_resume`'s line, so a script that always passes ``--resume`` works the
first time as well as after a crash.
"""

from __future__ import annotations

import logging
import os

__all__ = ["note_nothing_to_resume"]

log = logging.getLogger("pcsg_bench")


def note_nothing_to_resume(out: str | os.PathLike[str], what: str, why: str = "") -> None:
    """Log that ``--resume`` found nothing of ``what`` in ``out`` and a new one starts."""
    detail = f" ({why})" if why else ""
    log.warning(f"--resume: nothing to resume in {out}{detail}: a new {what} starts there")
