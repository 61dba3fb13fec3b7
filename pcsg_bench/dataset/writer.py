"""Writing a dataset: :class:`DatasetWriter` (the process that owns the folder) and
:func:`encode_episode` (any process).

Protocol for a parallel collection::

    writer = DatasetWriter(out, env_id=..., sensor_preset="small", expert_version=..., config=cfg)
    todo = [e for e in planned_episode_ids if e not in writer.completed_episodes()]
    # each worker (a local process or a Ray task on another node), for an episode of todo:
    encoded = encode_episode(episode_id, frames, meta, features, drop_infractions)
    # main process, as each worker's episode arrives:
    writer.store(encoded)                  # or writer.write_episode(...) in one process
    # main process, after every episode has arrived:
    writer.finalize()                      # info.json + stats.json

Workers never write into the dataset folder: an episode whose worker dies leaves nothing, and
the folder need not be shared with the workers' machines. An episode is written in one atomic
rename (see :mod:`pcsg_bench.dataset.storage`), so it is complete or absent whatever instant the
process dies at; ``completed_episodes`` after a crash returns exactly the episodes that need no
re-recording. Writers in different processes (``DatasetWriter.open`` of the same folder) never
touch each other's files as long as they write different episodes: their temporary files carry
a per-process token.
"""

from __future__ import annotations

import io
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcsg_bench.core.atomic import atomic_create, atomic_write
from pcsg_bench.core.locks import LOCK_FILES
from pcsg_bench.dataset.index import RESERVED_META_KEYS, load_collection, scan_episodes, write_index
from pcsg_bench.dataset.schema import (
    FeatureSpec,
    dataset_features,
    features_to_dict,
    validate_frames,
)
from pcsg_bench.dataset.stats import episode_stats
from pcsg_bench.dataset.storage import (
    COLLECTION_FILE,
    EPISODES_DIR,
    FORMAT_NAME,
    FORMAT_VERSION,
    WRITERS_DIR,
    DatasetError,
    WriterLock,
    check_episode_id,
    dropped_path,
    episode_path,
    json_bytes,
    read_episode_record,
    read_json,
    remove_stale_temporaries,
    temp_token,
    to_jsonable,
    write_episode_npz,
)
from pcsg_bench.envs.sensors import SensorPreset, get_sensor_preset

#: Metadata every episode must carry (the rest of ``meta`` is free-form JSON).
REQUIRED_META_KEYS = ("town", "route", "seed", "infractions")


def _check_meta(meta: Mapping, n_frames: int, episode_id: str) -> dict:
    if not isinstance(meta, Mapping):
        raise ValueError(f"episode {episode_id}: meta must be a dict, got {type(meta).__name__}")
    missing = [k for k in REQUIRED_META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"episode {episode_id}: meta misses {missing}")
    reserved = sorted(RESERVED_META_KEYS.intersection(meta) - {"n_frames"})
    if reserved:
        raise ValueError(f"episode {episode_id}: meta keys {reserved} are set by the dataset")
    out = to_jsonable(dict(meta), f"episode {episode_id} meta")
    assert isinstance(out, dict)
    if not isinstance(out["town"], str) or not out["town"]:
        raise ValueError(f"episode {episode_id}: meta['town'] must be a non-empty string")
    if isinstance(out["route"], bool) or not isinstance(out["route"], (str, int)):
        raise ValueError(f"episode {episode_id}: meta['route'] must be a route name or id")
    if isinstance(out["seed"], bool) or not isinstance(out["seed"], int):
        raise ValueError(f"episode {episode_id}: meta['seed'] must be an integer")
    inf = out["infractions"]
    if not isinstance(inf, dict) or not all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in inf.values()
    ):
        raise ValueError(
            f"episode {episode_id}: meta['infractions'] must map infraction name -> count >= 0"
        )
    if "n_frames" in out and out["n_frames"] != n_frames:
        raise ValueError(
            f"episode {episode_id}: meta['n_frames'] = {out['n_frames']} but the frames hold "
            f"{n_frames}"
        )
    out["n_frames"] = n_frames
    return out


def _differences(expected: dict, found: dict) -> list[str]:
    out = []
    for key in sorted(set(expected) | set(found)):
        a, b = expected.get(key), found.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            sub = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            out.append(f"{key} (differs in {sub})")
        else:
            out.append(f"{key} (dataset has {b!r}, requested {a!r})")
    return out


@dataclass(frozen=True)
class EncodedEpisode:
    """One validated episode, encoded as the bytes of its file (:func:`encode_episode`).

    Attributes:
        episode_id: The episode's id (its file name).
        n_frames: Frames it holds.
        dropped: True: the bytes are a ``.dropped.json`` record (dropped for its infractions),
            not an ``.npz``.
        data: The file's bytes (deterministic: the same episode gives the same bytes).
    """

    episode_id: str
    n_frames: int
    dropped: bool
    data: bytes


def encode_episode(
    episode_id: str,
    frames: Mapping[str, np.ndarray],
    meta: Mapping,
    features: Mapping[str, FeatureSpec],
    drop_infractions: bool,
) -> EncodedEpisode:
    """Validate an episode and encode its file, without touching any folder.

    A collection's workers encode (the costly compression) and send the bytes to the process
    that holds the dataset, which stores them (:meth:`DatasetWriter.store`); the arguments are
    those of :meth:`DatasetWriter.write_episode` plus the dataset's features and drop rule.

    Raises:
        ValueError: If the id, frames (naming the feature) or meta are invalid.
    """
    check_episode_id(episode_id)
    n_frames = validate_frames(frames, features)
    meta_doc = _check_meta(meta, n_frames, episode_id)
    if drop_infractions and any(v > 0 for v in meta_doc["infractions"].values()):
        record = {"episode_id": episode_id, "meta": meta_doc, "reason": "infractions"}
        return EncodedEpisode(episode_id, n_frames, True, json_bytes(record))
    doc = {
        "format_version": FORMAT_VERSION,
        "episode_id": episode_id,
        "meta": meta_doc,
        "stats": episode_stats(frames, features),
    }
    buf = io.BytesIO()
    write_episode_npz(buf, {name: frames[name] for name in features}, doc)
    return EncodedEpisode(episode_id, n_frames, False, buf.getvalue())


class DatasetWriter:
    """Creates or reopens a dataset directory and writes episodes into it.

    Args:
        root: Dataset directory; created if absent. An existing directory must be a pcsg-bench
            dataset created with the same parameters, or empty.
        env_id: Gymnasium id of the environment the episodes come from (``"PCSGUrban-v0"``).
        sensor_preset: Sensor preset (or its name) that fixes the image sizes.
        fps: Recording rate [Hz] (2: every 5th 10 Hz step, like TransFuser).
        expert_version: Version string of the expert that drove (datasets of different experts
            never mix).
        config: The collection parameters that determine which episodes are recorded and how
            (towns, routes, seeds, scenario settings, ...), stored in ``info.json``. Leave out
            settings that do not change the data (worker count, progress bars), or a resume with
            other such settings is refused.
        drop_infractions: Skip (do not store the frames of) episodes whose meta reports an
            infraction; they are listed in ``info.json`` ``dropped_episodes`` so that a resume
            does not record them again.
        extra_labels: The episodes also hold the optional labels
            (:data:`~pcsg_bench.dataset.schema.EXTRA_LABELS`); recorded in ``collection.json``
            and ``info.json`` as ``extra_labels``.
        rewards: The episodes also hold the reward features ``action`` and ``reward``
            (:data:`~pcsg_bench.dataset.schema.REWARD_FEATURES`, what offline RL needs);
            recorded in ``collection.json`` and ``info.json`` as ``rewards``.

    Raises:
        ValueError: On invalid arguments.
        DatasetError: If ``root`` holds a dataset created with different parameters (the
            message lists them), or is a non-empty directory that is not a dataset.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        *,
        env_id: str,
        sensor_preset: str | SensorPreset,
        fps: float = 2,
        expert_version: str,
        config: dict | None = None,
        drop_infractions: bool = False,
        extra_labels: bool = False,
        rewards: bool = False,
    ) -> None:
        if not isinstance(env_id, str) or not env_id:
            raise ValueError("env_id must be a non-empty string, e.g. 'PCSGUrban-v0'")
        if not isinstance(expert_version, str) or not expert_version:
            raise ValueError("expert_version must be a non-empty string")
        if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps < 1000:
            raise ValueError(f"fps must be a positive rate in Hz, got {fps!r}")
        self.root = Path(root)
        self.preset = get_sensor_preset(sensor_preset)
        self.extra_labels = bool(extra_labels)
        self.rewards = bool(rewards)
        self.features: dict[str, FeatureSpec] = dataset_features(
            self.preset, self.extra_labels, self.rewards
        )
        self.drop_infractions = bool(drop_infractions)
        collection = to_jsonable(
            {
                "format": FORMAT_NAME,
                "format_version": FORMAT_VERSION,
                "env_id": env_id,
                "sensor_preset": self.preset.to_dict(),
                "fps": fps,
                "features": features_to_dict(self.features),
                "expert_version": expert_version,
                "config": {} if config is None else config,
                "drop_infractions": self.drop_infractions,
                "extra_labels": self.extra_labels,
                "rewards": self.rewards,
            },
            "DatasetWriter config",
        )
        assert isinstance(collection, dict)
        self.collection = collection
        self._lock: WriterLock | None = None
        self._create_or_check(collection)
        #: Temporary files of crashed writers removed when this writer opened the dataset.
        self.removed_temporaries: list[Path] = remove_stale_temporaries(self.root)

    @classmethod
    def open(cls, root: str | os.PathLike) -> DatasetWriter:
        """Reopen an existing dataset with the parameters it was created with (for workers).

        Raises:
            FileNotFoundError: If ``root`` has no ``collection.json``.
            DatasetError: If that file is corrupt, or its schema differs from this version's.
        """
        c = load_collection(root)
        return cls(
            root,
            env_id=c["env_id"],
            sensor_preset=c["sensor_preset"]["name"],
            fps=c["fps"],
            expert_version=c["expert_version"],
            config=c["config"],
            drop_infractions=c.get("drop_infractions", False),
            extra_labels=c.get("extra_labels", False),
            rewards=c.get("rewards", False),
        )

    def _create_or_check(self, collection: dict) -> None:
        root = self.root
        if root.exists() and not root.is_dir():
            raise DatasetError(f"dataset path {root} exists and is not a directory")
        root.mkdir(parents=True, exist_ok=True)
        final = root / COLLECTION_FILE
        if not final.exists():
            foreign = sorted(
                p.name
                for p in root.iterdir()
                if temp_token(p.name) is None
                and p.name not in (WRITERS_DIR, EPISODES_DIR, *LOCK_FILES)
            )
            if foreign:
                raise DatasetError(
                    f"{root} is not empty and is not a pcsg-bench dataset (no {COLLECTION_FILE}; "
                    f"found {foreign[:5]}); choose a new or empty directory"
                )
        # The lock comes first: every temporary file must belong to a live, locked token, or a
        # concurrent writer's clean-up would take it for a crashed writer's leftover.
        self._lock = WriterLock(root / WRITERS_DIR)
        try:
            if not final.exists():
                atomic_create(final, json_bytes(collection), self._lock.token)
            found = read_json(final, "dataset collection file")
            if found != collection:
                if found.get("format") != FORMAT_NAME:
                    raise DatasetError(f"{final} is not a pcsg-bench dataset collection file")
                diff = _differences(collection, found)
                raise DatasetError(
                    f"dataset {root} was created with other parameters: {'; '.join(diff)}. "
                    f"Refusing to mix episodes; use another --out directory."
                )
            (root / EPISODES_DIR).mkdir(exist_ok=True)
        except BaseException:
            self.close()
            raise

    # -- episodes ---------------------------------------------------------------------------

    def _check_lock(self) -> WriterLock:
        if self._lock is None:
            raise RuntimeError(f"DatasetWriter for {self.root} is closed")
        if self._lock.pid != os.getpid():
            # A forked child inherited the parent's lock; it needs its own token and lock so
            # that the parent's death does not make the child's temporaries look stale.
            self._lock.release()  # closes the inherited descriptor only (not the parent's file)
            self._lock = WriterLock(self.root / WRITERS_DIR)
        return self._lock

    def _complete(self, episode_id: str) -> bool:
        if dropped_path(self.root, episode_id).exists():
            return True
        path = episode_path(self.root, episode_id)
        if not path.exists():
            return False
        try:
            read_episode_record(path)
        except DatasetError:
            return False
        return True

    def write_episode(
        self,
        episode_id: str,
        frames: Mapping[str, np.ndarray],
        meta: Mapping,
        *,
        overwrite: bool = False,
    ) -> Path:
        """Validate and store one episode atomically (:func:`encode_episode`, then :meth:`store`).

        Args:
            episode_id: Unique id, used as the file name (letters, digits, ``_``, ``-``), e.g.
                ``"town01-r003-s0"``.
            frames: Feature name -> array with the frames along axis 0; exactly the schema's
                features, dtypes and per-frame shapes (see :func:`stack_frames`).
            meta: JSON-serialisable episode metadata. Required: ``town`` (str), ``route``
                (name or id), ``seed`` (int), ``infractions`` (infraction name -> count; any
                count > 0 flags the episode). Typical extras: ``status``,
                ``route_completion``, ``score``. ``n_frames`` is set from the frames.
            overwrite: Replace an episode already recorded under this id (default: refuse).

        Returns:
            The written file: ``episodes/<id>.npz``, or ``episodes/<id>.dropped.json`` when the
            episode was dropped for its infractions (``drop_infractions``).

        Raises:
            ValueError: If the id, frames (naming the feature) or meta are invalid.
            FileExistsError: If the episode was already recorded and ``overwrite`` is False.
        """
        self._check_lock()  # a closed writer fails before the costly encoding
        encoded = encode_episode(episode_id, frames, meta, self.features, self.drop_infractions)
        return self.store(encoded, overwrite=overwrite)

    def store(self, encoded: EncodedEpisode, *, overwrite: bool = False) -> Path:
        """Store an episode encoded by :func:`encode_episode` (in any process) atomically.

        The encoding must come from this dataset's features and ``drop_infractions`` (a
        collection's workers encode with the collection's config, which made this writer).

        Returns:
            The written file (as :meth:`write_episode`).

        Raises:
            FileExistsError: If the episode was already recorded and ``overwrite`` is False.
        """
        lock = self._check_lock()
        episode_id = encoded.episode_id
        npz, dropped = episode_path(self.root, episode_id), dropped_path(self.root, episode_id)
        if not overwrite and self._complete(episode_id):
            raise FileExistsError(
                f"episode {episode_id} is already recorded in {self.root} (overwrite=True replaces)"
            )
        out, stale = (dropped, npz) if encoded.dropped else (npz, dropped)
        atomic_write(out, lambda fh: fh.write(encoded.data), token=lock.token)
        if overwrite:  # an episode is either recorded or dropped, never both
            try:
                stale.unlink()
            except FileNotFoundError:
                pass
        return out

    def completed_episodes(self) -> set[str]:
        """Ids of the episodes that are stored completely (recorded or dropped).

        A resumed collection records exactly the planned episodes not in this set. Unreadable
        episode files (truncated or corrupt) are not complete; a warning names each, and
        recording the episode again replaces it.
        """
        recorded, dropped, corrupt = scan_episodes(self.root)
        for msg in corrupt:
            warnings.warn(f"{msg}; the episode will be recorded again", stacklevel=2)
        return set(recorded) | set(dropped)

    def finalize(self) -> dict:
        """Write ``info.json`` and ``stats.json`` (call once every worker has finished).

        Returns:
            The ``info.json`` document.

        Raises:
            DatasetError: If an episode file is unreadable (named in the message).
        """
        lock = self._check_lock()
        remove_stale_temporaries(self.root)
        return write_index(self.root, lock.token)

    def close(self) -> None:
        """Release this writer's lock (idempotent). Episodes already written stay complete."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __getstate__(self) -> dict:
        # A pickled writer (sent to a spawned worker) reopens its own lock on first use.
        state = self.__dict__.copy()
        state["_lock"] = None if self._lock is None else _ReopenMarker()
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if isinstance(self._lock, _ReopenMarker):
            self._lock = WriterLock(self.root / WRITERS_DIR)

    def __repr__(self) -> str:
        return f"DatasetWriter({str(self.root)!r}, preset={self.preset.name!r})"


class _ReopenMarker:
    """Placeholder for a writer lock across pickling (locks are per process)."""
