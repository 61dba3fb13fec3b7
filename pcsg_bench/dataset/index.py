"""The dataset index: building ``info.json``/``stats.json`` from a directory and reading them back.

``info.json`` and ``stats.json`` are pure functions of ``collection.json`` and the episode files
(episodes sorted by id), so an interrupted-and-resumed collection produces byte-identical index
files to an uninterrupted one, and a lost or stale index can always be rebuilt
(:func:`rebuild_info`). Neither file holds a wall-clock time.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from pcsg_bench.core.atomic import atomic_write
from pcsg_bench.dataset.schema import EXTRA_LABELS, REWARD_FEATURES, FeatureSpec, dataset_features
from pcsg_bench.dataset.stats import aggregate_stats
from pcsg_bench.dataset.storage import (
    COLLECTION_FILE,
    DROPPED_SUFFIX,
    EPISODE_ID_RE,
    EPISODE_SUFFIX,
    EPISODES_DIR,
    FORMAT_NAME,
    FORMAT_VERSION,
    INFO_FILE,
    STATS_FILE,
    WRITERS_DIR,
    DatasetError,
    WriterLock,
    json_bytes,
    read_episode_record,
    read_json,
    remove_stale_temporaries,
    temp_token,
)

#: Keys of an ``info.json`` episode entry set by the dataset itself (not by the recorder's meta).
RESERVED_META_KEYS = frozenset({"id", "file", "n_frames", "flagged"})


def _check_format(doc: dict, path: Path, what: str) -> None:
    if doc.get("format") != FORMAT_NAME:
        raise DatasetError(f"{path} is not a pcsg-bench {what} (format {doc.get('format')!r})")
    version = doc.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise DatasetError(
            f"{path} has format version {version!r}; this pcsg-bench reads versions up to "
            f"{FORMAT_VERSION} (upgrade pcsg-bench)"
        )


def load_collection(root: str | os.PathLike) -> dict:
    """Load a dataset's fixed collection parameters (``collection.json``).

    Raises:
        FileNotFoundError: If the file does not exist.
        DatasetError: Naming the file if it is corrupt or of an unsupported format.
    """
    path = Path(root) / COLLECTION_FILE
    doc = read_json(path, "dataset collection file")
    _check_format(doc, path, "dataset collection file")
    for key in ("env_id", "sensor_preset", "fps", "features", "expert_version", "config"):
        if key not in doc:
            raise DatasetError(f"corrupt dataset collection file {path}: no {key!r}")
    return doc


def _episode_files(root: Path) -> tuple[list[tuple[str, Path]], list[tuple[str, Path]]]:
    """(recorded episodes, dropped episodes) present in ``root/episodes``, sorted by id."""
    folder = root / EPISODES_DIR
    recorded, dropped = [], []
    if folder.is_dir():
        for f in sorted(folder.iterdir()):
            name = f.name
            if temp_token(name) is not None or not f.is_file():
                continue
            if name.endswith(DROPPED_SUFFIX):
                eid = name[: -len(DROPPED_SUFFIX)]
                if EPISODE_ID_RE.fullmatch(eid):
                    dropped.append((eid, f))
            elif name.endswith(EPISODE_SUFFIX):
                eid = name[: -len(EPISODE_SUFFIX)]
                if EPISODE_ID_RE.fullmatch(eid):
                    recorded.append((eid, f))
    return recorded, dropped


def scan_episodes(root: str | os.PathLike) -> tuple[dict[str, dict], dict[str, dict], list[str]]:
    """Read the metadata of every complete episode in a dataset directory.

    Returns:
        ``(recorded, dropped, corrupt)``: recorded episode id -> its metadata document (see
        :func:`~pcsg_bench.dataset.storage.read_episode_record`), dropped episode id -> its
        record, and the messages of the episode files that could not be read (truncated or
        corrupt); all sorted by episode id.
    """
    root = Path(root)
    recorded_files, dropped_files = _episode_files(root)
    recorded: dict[str, dict] = {}
    dropped: dict[str, dict] = {}
    corrupt: list[str] = []
    for eid, f in recorded_files:
        try:
            recorded[eid] = read_episode_record(f)
        except DatasetError as exc:
            corrupt.append(str(exc))
    for eid, f in dropped_files:
        try:
            doc = read_json(f, "dropped-episode record")
        except DatasetError as exc:
            corrupt.append(str(exc))
            continue
        if doc.get("episode_id") != eid or "meta" not in doc:
            corrupt.append(f"corrupt dropped-episode record {f}: wrong or missing episode_id/meta")
            continue
        dropped[eid] = doc
    return recorded, dropped, corrupt


def _sort_values(values: Iterable) -> list:
    # Routes may be ids (int) or names (str); ints sort first, each kind in its natural order.
    return sorted(set(values), key=lambda v: (isinstance(v, str), v))


def _flagged(meta: dict) -> bool:
    return any(int(v) > 0 for v in meta.get("infractions", {}).values())


def build_info(collection: dict, recorded: dict[str, dict], dropped: dict[str, dict]) -> dict:
    """The ``info.json`` document of a dataset (pure function of its inputs).

    Args:
        collection: The ``collection.json`` document.
        recorded: Recorded episode id -> metadata document.
        dropped: Dropped episode id -> record.

    Returns:
        The index document; see the module docstring of :mod:`pcsg_bench.dataset`.
    """
    fps = collection["fps"]
    episodes = []
    per_town: dict[str, dict] = {}
    infractions: dict[str, int] = {}
    for eid in sorted(recorded):
        meta = recorded[eid]["meta"]
        flagged = _flagged(meta)
        entry = {
            **meta,
            "id": eid,
            "file": f"{EPISODES_DIR}/{eid}{EPISODE_SUFFIX}",
            "flagged": flagged,
        }
        episodes.append(entry)
        town = per_town.setdefault(meta["town"], {"episodes": 0, "frames": 0, "flagged": 0})
        town["episodes"] += 1
        town["frames"] += int(meta["n_frames"])
        town["flagged"] += int(flagged)
        for name, count in meta["infractions"].items():
            infractions[name] = infractions.get(name, 0) + int(count)
    dropped_entries = [
        {**dropped[eid]["meta"], "id": eid, "reason": dropped[eid].get("reason", "")}
        for eid in sorted(dropped)
    ]
    frames = sum(int(e["n_frames"]) for e in episodes)
    flagged_ids = [e["id"] for e in episodes if e["flagged"]]
    return {
        "format": FORMAT_NAME,
        "format_version": collection["format_version"],
        "env_id": collection["env_id"],
        "sensor_preset": collection["sensor_preset"],
        "fps": fps,
        "expert_version": collection["expert_version"],
        "drop_infractions": collection.get("drop_infractions", False),
        "extra_labels": collection.get("extra_labels", False),
        "rewards": collection.get("rewards", False),
        "config": collection["config"],
        "features": collection["features"],
        "towns": sorted(per_town),
        "routes": _sort_values(e["route"] for e in episodes),
        "seeds": _sort_values(e["seed"] for e in episodes),
        "episodes": episodes,
        "dropped_episodes": dropped_entries,
        "totals": {
            "episodes": len(episodes),
            "frames": frames,
            "duration_s": frames / fps,
            "flagged_episodes": len(flagged_ids),
            "flagged_episode_ids": flagged_ids,
            "dropped_episodes": len(dropped_entries),
            "infractions": dict(sorted(infractions.items())),
            "per_town": per_town,
        },
    }


def features_from_info(info: dict) -> dict[str, FeatureSpec]:
    """Rebuild the :class:`FeatureSpec` schema stored in an ``info.json``/``collection.json``."""
    out = {}
    for name, d in info["features"].items():
        out[name] = FeatureSpec(
            dtype=d["dtype"],
            shape=tuple(d["shape"]),
            classes=tuple(d["classes"]) if "classes" in d else None,
            components=tuple(d["components"]) if "components" in d else None,
            low=tuple(d["low"]) if isinstance(d.get("low"), list) else d.get("low"),
            high=tuple(d["high"]) if isinstance(d.get("high"), list) else d.get("high"),
            nan_allowed=bool(d.get("nan_allowed", False)),
            nan_rows=bool(d.get("nan_rows", False)),
        )
    return out


def write_index(root: Path, token: str) -> dict:
    """Scan ``root`` and (re)write ``info.json`` and ``stats.json`` atomically.

    Args:
        root: The dataset directory.
        token: Temporary-file owner token of the calling writer (it must hold its lock).

    Returns:
        The ``info.json`` document.

    Raises:
        DatasetError: If an episode file is corrupt or truncated (every such file is named);
            re-record it (``collect --resume`` does) or delete it, then finalize again.
    """
    collection = load_collection(root)
    recorded, dropped, corrupt = scan_episodes(root)
    if corrupt:
        raise DatasetError(
            f"cannot index {root}: {len(corrupt)} unreadable episode file(s) (re-record them "
            f"with `collect --resume`, or delete them):\n  " + "\n  ".join(corrupt)
        )
    info = build_info(collection, recorded, dropped)
    # Statistic kinds belong to the code's schema, not to the file; a dataset written with
    # another schema version is still indexed, but its stats.json then holds no statistics.
    try:
        schema = dataset_features(
            collection["sensor_preset"]["name"],
            collection.get("extra_labels", False),
            collection.get("rewards", False),
        )
    except ValueError:
        schema = {}
    if {n: s.to_dict() for n, s in schema.items()} != collection["features"]:
        schema = features_from_info(collection)
    stats = {
        "format": FORMAT_NAME,
        "format_version": collection["format_version"],
        **aggregate_stats((recorded[eid]["stats"] for eid in sorted(recorded)), schema),
    }
    atomic_write(root / STATS_FILE, lambda fh: fh.write(json_bytes(stats)), token=token)
    atomic_write(root / INFO_FILE, lambda fh: fh.write(json_bytes(info)), token=token)
    return info


def rebuild_info(root: str | os.PathLike) -> dict:
    """Rebuild ``info.json`` and ``stats.json`` from a dataset directory's episode files.

    Use it when a collection was never finalized (crashed, or its main process was killed) or
    after deleting or re-recording episodes by hand. Stale temporaries of dead writers are
    removed first.

    Args:
        root: The dataset directory (must hold ``collection.json``).

    Returns:
        The new ``info.json`` document.

    Raises:
        FileNotFoundError: If ``root`` or its ``collection.json`` does not exist.
        DatasetError: If an episode file is unreadable (named in the message).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"dataset directory not found: {root}")
    load_collection(root)  # fail before creating anything in a directory that is no dataset
    lock = WriterLock(root / WRITERS_DIR)
    try:
        remove_stale_temporaries(root)
        return write_index(root, lock.token)
    finally:
        lock.release()


def load_dataset_info(root: str | os.PathLike) -> dict:
    """Load a dataset's ``info.json``.

    Args:
        root: The dataset directory.

    Returns:
        The ``info.json`` document.

    Raises:
        FileNotFoundError: If ``root`` does not exist or holds no pcsg-bench dataset.
        DatasetError: Naming the file if ``info.json`` is corrupt or of an unsupported format,
            or if it is missing while episodes exist (then the message says how to rebuild it).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"dataset directory not found: {root}")
    path = root / INFO_FILE
    if not path.exists():
        recorded, dropped = _episode_files(root)
        if recorded or dropped or (root / COLLECTION_FILE).exists():
            raise DatasetError(
                f"{path} is missing: the collection in {root} was not finalized "
                f"({len(recorded)} episode file(s) present). Rebuild the index with "
                f'`python -c "from pcsg_bench.dataset import rebuild_info; '
                f"rebuild_info('{root}')\"`, or finish the collection with `collect --resume`."
            )
        raise FileNotFoundError(f"not a pcsg-bench dataset: no {INFO_FILE} in {root}")
    info = read_json(path, "dataset index")
    _check_format(info, path, "dataset index")
    for key in ("env_id", "sensor_preset", "fps", "features", "episodes", "totals"):
        if key not in info:
            raise DatasetError(f"corrupt dataset index {path}: no {key!r}")
    return info


def load_dataset_stats(root: str | os.PathLike) -> dict:
    """Load a dataset's ``stats.json`` (feature moments, class histograms, rates).

    Raises:
        FileNotFoundError: If the file does not exist.
        DatasetError: Naming the file if it is corrupt.
    """
    path = Path(root) / STATS_FILE
    doc = read_json(path, "dataset statistics")
    _check_format(doc, path, "dataset statistics")
    return doc


def split_by_town(info: dict, val_towns: Iterable[str]) -> tuple[list[str], list[str]]:
    """Split a dataset's episodes into training and validation sets by town.

    Args:
        info: An ``info.json`` document (:func:`load_dataset_info`).
        val_towns: Towns whose episodes form the validation set.

    Returns:
        ``(train_episode_ids, val_episode_ids)``, each sorted.

    Raises:
        ValueError: If ``val_towns`` is empty, names a town the dataset does not have, or covers
            every town (leaving nothing to train on).
    """
    val = set(val_towns)
    towns = {e["town"] for e in info["episodes"]}
    if not val:
        raise ValueError("split_by_town needs at least one validation town")
    unknown = sorted(val - towns)
    if unknown:
        raise ValueError(f"unknown validation town(s) {unknown}; dataset towns: {sorted(towns)}")
    if val >= towns:
        raise ValueError(f"validation towns {sorted(val)} cover every town; nothing to train on")
    train = sorted(e["id"] for e in info["episodes"] if e["town"] not in val)
    valid = sorted(e["id"] for e in info["episodes"] if e["town"] in val)
    return train, valid


def _human_bytes(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    raise AssertionError("unreachable")


def _disk_usage(root: Path) -> int:
    total = 0
    for dirpath, _, files in os.walk(root):
        for name in files:
            try:
                total += (Path(dirpath) / name).stat().st_size
            except FileNotFoundError:  # a file removed while walking
                pass
    return total


def _table(rows: list[list[str]], indent: str = "  ") -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [
        indent + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
        for r in rows
    ]


def dataset_info(root: str | os.PathLike) -> str:
    """Human-readable summary of a dataset, printed by ``pcsg-bench dataset info DIR``.

    Args:
        root: The dataset directory.

    Returns:
        Multi-line text: header (env id, preset, fps, expert, whether the extra labels and
        the rewards were recorded), the feature schema (name, dtype,
        shape, meaning), totals (episodes, frames, duration, flagged and dropped episodes,
        infractions, size on disk) and per-town counts.

    Raises:
        FileNotFoundError, DatasetError: As :func:`load_dataset_info`.
    """
    root = Path(root)
    info = load_dataset_info(root)
    preset = info["sensor_preset"]
    totals = info["totals"]
    try:
        docs = {n: s.doc for n, s in dataset_features(preset["name"], True, True).items()}
    except ValueError:  # a preset this version does not know
        docs = {}
    extra = f"recorded ({', '.join(EXTRA_LABELS)})" if info.get("extra_labels") else "not recorded"
    rewards = (
        f"recorded ({', '.join(REWARD_FEATURES)})"
        if info.get("rewards")
        else "not recorded (collected before format version 3)"
    )
    lines = [
        f"pcsg-bench dataset {root}",
        f"  format {info['format']} v{info['format_version']}, env {info['env_id']}, "
        f"expert {info.get('expert_version', '?')}, {info['fps']} Hz",
        f"  sensors {preset['name']}: rgb {preset['rgb_height']}x{preset['rgb_width']} "
        f"(FOV {preset['fov_deg']} deg), bev {preset['bev_size']}x{preset['bev_size']} at "
        f"{preset['bev_px_per_m']} px/m",
        f"  extra labels {extra}",
        f"  rewards {rewards}",
        "",
        "features (per frame):",
    ]
    rows = [["name", "dtype", "shape", "meaning"]]
    for name, d in info["features"].items():
        rows.append([name, d["dtype"], str(tuple(d["shape"])), docs.get(name, "")])
    lines += _table(rows)
    lines += [
        "",
        "totals:",
        f"  episodes          {totals['episodes']}",
        f"  frames            {totals['frames']} ({totals['duration_s']:.1f} s of driving)",
        f"  flagged episodes  {totals['flagged_episodes']} (expert committed an infraction)",
        f"  dropped episodes  {totals.get('dropped_episodes', 0)}",
        f"  size on disk      {_human_bytes(_disk_usage(root))}",
    ]
    if totals.get("infractions"):
        counts = ", ".join(f"{k}={v}" for k, v in totals["infractions"].items())
        lines.append(f"  infractions       {counts}")
    lines += ["", "per town:"]
    rows = [["town", "episodes", "frames", "flagged"]]
    for town, t in totals["per_town"].items():
        rows.append([town, str(t["episodes"]), str(t["frames"]), str(t["flagged"])])
    lines += _table(rows)
    if totals["flagged_episode_ids"]:
        shown = totals["flagged_episode_ids"][:20]
        more = len(totals["flagged_episode_ids"]) - len(shown)
        lines += [
            "",
            "flagged episodes: " + ", ".join(shown) + (f" (+{more} more)" if more else ""),
        ]
    return "\n".join(lines) + "\n"
