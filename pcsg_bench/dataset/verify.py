"""Checking a whole dataset directory: every episode file, the statistics and the settings.

``dataset info`` reads only ``info.json``; :func:`verify_dataset` (``pcsg-bench dataset verify``)
also decodes every episode file (so a truncated archive, a CRC mismatch or a member of the wrong
dtype/shape is found before a training run meets it), reads ``stats.json`` and checks that
``collection.json`` holds the settings ``info.json`` was built from. It never writes.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pcsg_bench.dataset.index import (
    features_from_info,
    load_collection,
    load_dataset_info,
    load_dataset_stats,
)
from pcsg_bench.dataset.schema import FeatureSpec
from pcsg_bench.dataset.storage import (
    COLLECTION_FILE,
    EPISODE_ID_RE,
    EPISODE_SUFFIX,
    EPISODES_DIR,
    INFO_FILE,
    STATS_FILE,
    DatasetError,
    read_episode,
    read_episode_record,
    resolve_episode_file,
)

#: ``collection.json`` keys copied into ``info.json`` (with their default when absent).
SETTING_KEYS = {
    "env_id": None,
    "sensor_preset": None,
    "fps": None,
    "features": None,
    "expert_version": None,
    "config": None,
    "drop_infractions": False,
    "extra_labels": False,
    "rewards": False,
}


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one file of a dataset.

    Attributes:
        path: The broken file (or the dataset folder).
        message: What is wrong, and what to do where that helps.
    """

    path: Path
    message: str

    def __str__(self) -> str:
        # Messages of the dataset readers already name their file; do not say it twice.
        return self.message if str(self.path) in self.message else f"{self.path}: {self.message}"


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify_dataset` checked and found.

    Attributes:
        root: The dataset directory.
        episodes: Number of episode files checked.
        problems: Everything found wrong, in check order (settings, statistics, episodes).
    """

    root: Path
    episodes: int
    problems: tuple[Problem, ...]

    @property
    def ok(self) -> bool:
        """True when nothing is wrong."""
        return not self.problems

    def summary(self) -> str:
        """One line: how many episodes were checked and how many files are broken."""
        broken = len({p.path for p in self.problems})
        if self.ok:
            return f"dataset {self.root}: OK ({self.episodes} episode file(s) checked)"
        return (
            f"dataset {self.root}: {broken} broken file(s), {len(self.problems)} problem(s) "
            f"({self.episodes} episode file(s) checked)"
        )


def _load(loader: Callable[[Path], dict], root: Path, name: str, out: list[Problem]) -> dict | None:
    """``loader(root)``, or None with a :class:`Problem` for ``root/name`` when it fails."""
    try:
        return loader(root)
    except (DatasetError, FileNotFoundError) as exc:
        out.append(Problem(root / name, str(exc)))
        return None


def _check_settings(root: Path, collection: dict, info: dict) -> list[Problem]:
    differ = [
        key
        for key, default in SETTING_KEYS.items()
        if collection.get(key, default) != info.get(key, default)
    ]
    if not differ:
        return []
    return [
        Problem(
            root / COLLECTION_FILE,
            f"settings {differ} differ from {INFO_FILE}'s (the index was built from another "
            f"collection; rebuild it with `rebuild_info` or restore collection.json)",
        )
    ]


def _check_stats(root: Path, stats: dict, info: dict | None) -> list[Problem]:
    if info is None:
        return []
    totals = info["totals"]
    want = {"episodes": totals.get("episodes"), "frames": totals.get("frames")}
    got = {key: stats.get(key) for key in want}
    if got == want:
        return []
    return [
        Problem(
            root / STATS_FILE,
            f"counts {got} do not match {INFO_FILE}'s totals {want} (stale statistics: "
            f"rebuild the index with `rebuild_info`)",
        )
    ]


def check_episode_file(
    path: Path, episode_id: str, n_frames: int | None, schema: dict[str, FeatureSpec]
) -> list[str]:
    """What is wrong with one episode file (empty when nothing is).

    Every feature member is decoded on its own (bounding memory to one feature of one episode),
    which makes ``zipfile`` verify its CRC.

    Args:
        path: The episode's ``.npz`` file.
        episode_id: The id the index gives it.
        n_frames: Its frame count in the index (None: take the one of its own metadata).
        schema: Feature name -> spec that every episode must hold.

    Returns:
        One message per problem, each naming the file.
    """
    if not path.is_file():
        return [f"episode file {path} (episode {episode_id!r}) is missing"]
    try:
        record = read_episode_record(path)
    except DatasetError as exc:
        return [str(exc)]
    meta = record["meta"] if isinstance(record["meta"], dict) else {}
    n = meta.get("n_frames", -1) if n_frames is None else n_frames
    problems = []
    if record["episode_id"] != episode_id:
        problems.append(
            f"episode file {path} holds episode {record['episode_id']!r}, "
            f"{INFO_FILE} says {episode_id!r}"
        )
    if meta.get("n_frames") != n:
        problems.append(
            f"episode file {path}: its metadata says {meta.get('n_frames')!r} frames, "
            f"{INFO_FILE} says {n}"
        )
    for name, spec in schema.items():
        try:
            arr = read_episode(path, [name])[name]
        except DatasetError as exc:
            problems.append(str(exc))
            continue
        want = (n, *spec.shape)
        if arr.dtype != spec.np_dtype or arr.shape != want:
            problems.append(
                f"episode file {path}: feature {name!r} is {arr.dtype}{arr.shape}, "
                f"the schema says {spec.dtype}{want}"
            )
    return problems


def _indexed_episodes(root: Path, info: dict) -> tuple[list[tuple[str, Path, int]], list[Problem]]:
    """(id, file, frame count) of every episode entry of ``info.json``, and bad entries."""
    out, problems = [], []
    for entry in info["episodes"]:
        try:
            out.append(
                (str(entry["id"]), resolve_episode_file(root, entry), int(entry["n_frames"]))
            )
        except DatasetError as exc:
            problems.append(Problem(root / INFO_FILE, str(exc)))
        except (KeyError, TypeError, ValueError) as exc:
            problems.append(Problem(root / INFO_FILE, f"malformed episode entry {entry!r}: {exc}"))
    return out, problems


def _unindexed_episodes(root: Path, indexed: set[Path]) -> list[Path]:
    """Episode files in ``episodes/`` that the index does not list."""
    folder = root / EPISODES_DIR
    if not folder.is_dir():
        return []
    return [
        f
        for f in sorted(folder.glob(f"*{EPISODE_SUFFIX}"))
        if EPISODE_ID_RE.fullmatch(f.name[: -len(EPISODE_SUFFIX)]) and f not in indexed
    ]


def _schema(root: Path, doc: dict | None, out: list[Problem]) -> dict[str, FeatureSpec]:
    """The feature schema of an ``info.json``/``collection.json`` document ({} if unreadable)."""
    if doc is None:
        return {}
    try:
        return features_from_info(doc)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        name = INFO_FILE if "episodes" in doc else COLLECTION_FILE
        out.append(Problem(root / name, f"malformed feature schema ({type(exc).__name__}: {exc})"))
        return {}


def verify_dataset(root: str | os.PathLike) -> VerifyReport:
    """Check every file of a dataset directory without changing any.

    Checks that ``collection.json``, ``info.json`` and ``stats.json`` exist and parse, that
    ``collection.json`` holds the settings of ``info.json``, that ``stats.json``'s episode and
    frame counts are the index's, that every indexed episode file lies inside the dataset,
    decodes, and holds every feature with the schema's dtype and shape and the index's frame
    count, and that no episode file is missing from the index.

    Args:
        root: The dataset directory.

    Returns:
        The report: episodes checked and every problem found, each naming its file.

    Raises:
        FileNotFoundError: If ``root`` is not a directory or holds neither ``info.json`` nor
            ``collection.json`` (it is no dataset at all).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"dataset directory not found: {root}")
    if not (root / INFO_FILE).exists() and not (root / COLLECTION_FILE).exists():
        raise FileNotFoundError(f"not a pcsg-bench dataset: no {INFO_FILE} in {root}")
    problems: list[Problem] = []
    collection = _load(load_collection, root, COLLECTION_FILE, problems)
    info = _load(load_dataset_info, root, INFO_FILE, problems)
    if collection is not None and info is not None:
        problems += _check_settings(root, collection, info)
    stats = _load(load_dataset_stats, root, STATS_FILE, problems)
    if stats is not None:
        problems += _check_stats(root, stats, info)
    episodes: list[tuple[str, Path, int | None]] = []
    if info is not None:
        episodes, bad_entries = _indexed_episodes(root, info)
        problems += bad_entries
        for f in _unindexed_episodes(root, {path for _, path, _ in episodes}):
            problems.append(Problem(f, f"not listed in {INFO_FILE} (rebuild the index)"))
    else:  # no usable index: still check what is on disk, against collection.json's schema
        episodes = [
            (f.name[: -len(EPISODE_SUFFIX)], f, None) for f in _unindexed_episodes(root, set())
        ]
    schema = _schema(root, info if info is not None else collection, problems)
    for eid, path, n in episodes:
        problems += [Problem(path, msg) for msg in check_episode_file(path, eid, n, schema)]
    return VerifyReport(root, len(episodes), tuple(problems))


def check_before_training(root: str | os.PathLike, info: dict, features: list[str]) -> None:
    """The quick check a training run makes before it writes anything.

    Not :func:`verify_dataset`'s full decode (minutes for a large dataset): ``stats.json``
    loads and matches the index's counts, and every indexed episode file opens as an archive
    whose directory lists each of ``features``. A truncated or missing file, or garbage
    statistics, so fail the run before its folder exists, not in its first epoch.

    Args:
        root: The dataset directory.
        info: Its ``info.json`` (the episodes to train on may be a subset of it; ``totals``
            stays the whole index's).
        features: The features the run reads.

    Raises:
        DatasetError: The first problem, naming its file and ``pcsg-bench dataset verify``.
    """
    root = Path(root)
    problems: list[Problem] = []
    stats = _load(load_dataset_stats, root, STATS_FILE, problems)
    if stats is not None:
        problems += _check_stats(root, stats, info)  # a subset keeps the index's totals
    episodes, bad = _indexed_episodes(root, info)
    problems += bad
    for eid, path, _ in episodes:
        message = _archive_problem(path, eid, features)
        if message:
            problems.append(Problem(path, message))
        if problems:
            break
    if problems:
        raise DatasetError(
            f"{problems[0].message} (check the whole dataset with: pcsg-bench dataset verify {root})"
        )


def _archive_problem(path: Path, episode_id: str, features: list[str]) -> str | None:
    """What keeps ``path`` from being read as an episode archive with ``features``, if anything."""
    import zipfile

    if not path.is_file():
        return f"episode file {path} (episode {episode_id!r}) is missing"
    try:
        with zipfile.ZipFile(path) as archive:
            members = {name.removesuffix(".npy") for name in archive.namelist()}
    except (OSError, zipfile.BadZipFile) as exc:
        return f"corrupt episode file {path}: {type(exc).__name__}: {exc}"
    missing = sorted(set(features) - members)
    return f"episode file {path} lacks feature(s) {missing}" if missing else None
