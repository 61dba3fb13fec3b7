"""One dataset from several (``pcsg-bench dataset merge``): the expert's data beside on-policy data.

On-policy relabelling (``collect --policy``, DAgger) records new episodes in a dataset of its own;
training reads one dataset. :func:`merge_datasets` makes a new dataset whose episode files are
hard links to the sources' (copies where the file system has no hard links): no frame is decoded
or rewritten, a merge of 30 K frames takes a second, and the sources stay as they are. The
sources must have the same schema (sensor preset, features, frame rate, expert version, optional
labels); their episode ids must differ (collections with different ``--seed`` give different
ids). The merged ``collection.json`` records each source's path and collection config, and every
episode keeps its own metadata (an on-policy episode's ``policy`` says who drove it).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from pcsg_bench.dataset.index import load_collection, scan_episodes
from pcsg_bench.dataset.storage import EPISODE_SUFFIX, EPISODES_DIR, DatasetError
from pcsg_bench.dataset.writer import DatasetWriter

__all__ = ["SAME_SCHEMA_KEYS", "merge_datasets"]

#: collection.json entries that must be equal in every source.
SAME_SCHEMA_KEYS = (
    "format_version",
    "env_id",
    "sensor_preset",
    "fps",
    "features",
    "expert_version",
    "extra_labels",
    "rewards",
)


def merge_datasets(sources: Sequence[str | os.PathLike], out: str | os.PathLike) -> dict:
    """Write the dataset ``out`` holding every recorded episode of ``sources``.

    Args:
        sources: Two or more dataset directories (finalized or not: the episode files count).
        out: A new (or empty) directory.

    Returns:
        The merged dataset's ``info.json`` document.

    Raises:
        ValueError: Fewer than two sources, a source listed twice, or ``out`` among them.
        FileExistsError: ``out`` already holds files.
        DatasetError: A source is not a dataset, their schemas differ (the entry named), or two
            sources hold the same episode id.
    """
    roots = [Path(s) for s in sources]
    out = Path(out)
    if len(roots) < 2:
        raise ValueError(f"merge needs two or more datasets, got {len(roots)}")
    resolved = [r.resolve() for r in roots]
    if len(set(resolved)) != len(resolved) or out.resolve() in resolved:
        raise ValueError("merge sources must be distinct datasets, and the output none of them")
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"{out} is not empty: choose a new directory for the merge")
    collections = [load_collection(r) for r in roots]
    first = collections[0]
    for root, c in zip(roots[1:], collections[1:], strict=True):
        for key in SAME_SCHEMA_KEYS:
            if c.get(key) != first.get(key):
                raise DatasetError(f"cannot merge {roots[0]} and {root}: their {key!r} differ")
    episodes: dict[str, Path] = {}
    for root in roots:
        recorded, _dropped, corrupt = scan_episodes(root)
        if corrupt:
            raise DatasetError(f"cannot merge {root}: {corrupt[0]}")
        for eid in recorded:
            if eid in episodes:
                raise DatasetError(
                    f"episode {eid} is in both {episodes[eid].parents[1]} and {root}: record one "
                    "of them with another --seed"
                )
            episodes[eid] = root / EPISODES_DIR / f"{eid}{EPISODE_SUFFIX}"
    merged = zip(roots, collections, strict=True)
    config = {"merged": [{"path": str(r), "config": c["config"]} for r, c in merged]}
    writer = DatasetWriter(
        out,
        env_id=first["env_id"],
        sensor_preset=first["sensor_preset"]["name"],
        fps=first["fps"],
        expert_version=first["expert_version"],
        config=config,
        drop_infractions=False,
        extra_labels=first.get("extra_labels", False),
        rewards=first.get("rewards", False),
    )
    try:
        folder = out / EPISODES_DIR
        folder.mkdir(exist_ok=True)
        for src in episodes.values():
            _link_or_copy(src, folder / src.name)
        return writer.finalize()
    finally:
        writer.close()


def _link_or_copy(src: Path, dst: Path) -> None:
    """A hard link of ``src`` at ``dst``; a copy across file systems or without links."""
    try:
        os.link(src, dst)
    except OSError:
        tmp = dst.with_name(f".{dst.name}.copy")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
