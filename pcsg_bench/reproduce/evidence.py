"""The evidence of a reproduction: its small files, copied to a folder that can be committed.

A reproduction folder holds a dataset (hundreds of MB) and checkpoints besides the files the
tables are made of. :func:`export_evidence` copies only the latter, in the same layout: the
protocol, the dataset's ``info.json`` / ``stats.json``, and per model its training record
(``metrics.jsonl``, ``train_config.json``, ``loss_curve.png``), the checkpoint choice, the
validation and evaluation ``results.json`` and ``efficiency.json``; then the tables and plots.
Every table cell is traceable: ``tables.json`` names each row's files by their path relative to
the folder, which is the same in the copy.

Because the layout is the same, copying an evidence folder's ``models/NAME`` back into a
reproduction folder marks that model finished for ``reproduce --resume`` (its ``efficiency.json``
is the last step), so a reproduction can go on from committed results on a fresh machine once
the dataset has been collected again (collection is deterministic).
"""

from __future__ import annotations

import shutil
from pathlib import Path

__all__ = ["EVIDENCE_PATTERNS", "export_evidence"]

#: Files of a reproduction folder that are evidence (glob patterns relative to it).
EVIDENCE_PATTERNS = (
    "reproduce.json",
    "tables.md",
    "tables.json",
    "table_*.png",
    "data/info.json",
    "data/stats.json",
    "models/*/choice.json",
    "models/*/efficiency.json",
    "models/*/eval/results.json",
    "models/*/val-*/results.json",
    "models/*/train/metrics.jsonl",
    "models/*/train/train_config.json",
    "models/*/train/loss_curve.png",
)


def export_evidence(run: str | Path, dest: str | Path) -> list[Path]:
    """Copy the evidence files of reproduction folder ``run`` into ``dest`` (same layout).

    Files already in ``dest`` with the same bytes are left alone; others are replaced (a copy to
    a temporary name, then a rename: an interrupted export leaves no half file).

    Returns:
        The files of ``dest`` that were written, sorted.

    Raises:
        FileNotFoundError: ``run`` is not a reproduction folder (no ``reproduce.json``).
    """
    run, dest = Path(run), Path(dest)
    if not (run / "reproduce.json").is_file():
        raise FileNotFoundError(f"{run} is not a reproduction folder (no reproduce.json)")
    written = []
    for pattern in EVIDENCE_PATTERNS:
        for src in sorted(run.glob(pattern)):
            target = dest / src.relative_to(run)
            if target.is_file() and target.read_bytes() == src.read_bytes():
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(target.name + ".tmp")
            shutil.copyfile(src, tmp)
            tmp.replace(target)
            written.append(target)
    return sorted(written)
