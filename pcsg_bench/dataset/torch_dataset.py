"""A PyTorch ``Dataset`` of dataset frames, loading whole episodes lazily through an LRU cache."""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from pcsg_bench.dataset.index import features_from_info, load_dataset_info
from pcsg_bench.dataset.storage import INFO_FILE, DatasetError, read_episode, resolve_episode_file


@dataclass(frozen=True)
class FrameInfo:
    """Where a dataset frame comes from.

    Attributes:
        episode: Episode id.
        town: Town the episode was driven in.
        route: Route name or id.
        seed: Episode seed.
        frame: Index of the frame within its episode.
    """

    episode: str
    town: str
    route: str | int
    seed: int
    frame: int


class DrivingDataset(Dataset):
    """Frames of a finalized dataset directory as dicts of tensors.

    Frames are indexed across episodes in ``info.json`` order (sorted by id). An item is the
    frame's features as tensors with the stored dtypes (``uint8`` images stay ``uint8``: the
    model normalises; ``int8`` labels stay ``int8``). A whole episode is decoded on first access
    to any of its frames and kept in an LRU cache of ``cache_episodes`` episodes, so reading an
    episode's frames in order decodes it once; with random access over many episodes, a sampler
    that draws frames episode by episode avoids re-decoding.

    The object holds no open files and pickles without its cache, so it works in a
    ``DataLoader`` with ``num_workers`` > 0 under fork, spawn or forkserver (each worker keeps its
    own cache).

    Args:
        root: The dataset directory (finalized: ``info.json`` present).
        towns: Only frames of episodes driven in these towns (default: all).
        episodes: Only these episode ids (default: all); combined with ``towns`` by intersection.
        features: Only load and return these features (default: all in the schema).
        cache_episodes: Number of decoded episodes kept in memory (0 disables caching).

    Raises:
        FileNotFoundError, DatasetError: If the dataset or its ``info.json`` is missing/corrupt,
            or an episode's ``file`` entry leads outside the dataset directory.
        ValueError: If a town, episode or feature is unknown, or ``cache_episodes`` < 0.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        *,
        towns: list[str] | None = None,
        episodes: list[str] | None = None,
        features: list[str] | None = None,
        cache_episodes: int = 8,
    ) -> None:
        if isinstance(cache_episodes, bool) or not isinstance(cache_episodes, int):
            raise ValueError(f"cache_episodes must be an int >= 0, got {cache_episodes!r}")
        if cache_episodes < 0:
            raise ValueError(f"cache_episodes must be >= 0, got {cache_episodes}")
        self.root = Path(root)
        self.info = load_dataset_info(self.root)
        self.schema = features_from_info(self.info)
        if features is None:
            features = list(self.schema)
        unknown = sorted(set(features) - set(self.schema))
        if unknown:
            raise ValueError(f"unknown feature(s) {unknown}; dataset features: {list(self.schema)}")
        self.features: list[str] = list(features)
        entries = self.info["episodes"]
        if towns is not None:
            known = {e["town"] for e in entries}
            bad = sorted(set(towns) - known)
            if bad:
                raise ValueError(f"unknown town(s) {bad}; dataset towns: {sorted(known)}")
            entries = [e for e in entries if e["town"] in set(towns)]
        if episodes is not None:
            known = {e["id"] for e in self.info["episodes"]}
            bad = sorted(set(episodes) - known)
            if bad:
                raise ValueError(f"unknown episode(s) {bad[:10]} in dataset {self.root}")
            entries = [e for e in entries if e["id"] in set(episodes)]
        self._entries: list[dict] = entries
        self._by_id: dict[str, dict] = {e["id"]: e for e in entries}
        # Checked here, before any DataLoader worker starts, so a bad entry fails at once.
        self._files: dict[str, Path] = {
            e["id"]: resolve_episode_file(self.root, e) for e in entries
        }
        counts = np.array([int(e["n_frames"]) for e in entries], dtype=np.int64)
        #: Global index of each episode's first frame, plus the total at the end.
        self._starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.cache_episodes = cache_episodes
        self._cache: OrderedDict[str, dict[str, np.ndarray]] = OrderedDict()

    # -- indexing ---------------------------------------------------------------------------

    @property
    def episode_ids(self) -> list[str]:
        """Ids of the episodes in this dataset view, in index order."""
        return [e["id"] for e in self._entries]

    @property
    def towns(self) -> list[str]:
        """Towns of the episodes in this view, sorted."""
        return sorted({e["town"] for e in self._entries})

    def __len__(self) -> int:
        return int(self._starts[-1])

    def _locate(self, index: int) -> tuple[int, int]:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise TypeError(f"frame index must be an int, got {type(index).__name__}")
        n = len(self)
        i = int(index) + n if index < 0 else int(index)
        if not 0 <= i < n:
            raise IndexError(f"frame index {index} out of range for {n} frames")
        ep = int(np.searchsorted(self._starts, i, side="right")) - 1
        return ep, i - int(self._starts[ep])

    def frame_info(self, index: int) -> FrameInfo:
        """Episode, town, route, seed and in-episode frame number of frame ``index``."""
        ep, frame = self._locate(index)
        e = self._entries[ep]
        return FrameInfo(e["id"], e["town"], e["route"], int(e["seed"]), frame)

    def episode_frames(self, episode_id: str) -> range:
        """Global frame indices of one episode (in this view)."""
        for k, e in enumerate(self._entries):
            if e["id"] == episode_id:
                return range(int(self._starts[k]), int(self._starts[k + 1]))
        raise ValueError(f"episode {episode_id!r} is not in this dataset view")

    # -- loading ----------------------------------------------------------------------------

    def load_episode(self, episode_id: str) -> dict[str, np.ndarray]:
        """Decoded arrays of one episode (through the cache; do not modify them in place).

        Raises:
            DatasetError: Naming the file if it is missing, corrupt, truncated or does not
                match the schema and frame count of ``info.json``.
        """
        cached = self._cache.get(episode_id)
        if cached is not None:
            self._cache.move_to_end(episode_id)
            return cached
        entry = self._by_id.get(episode_id)
        if entry is None:
            raise ValueError(f"episode {episode_id!r} is not in this dataset view")
        path = self._files[episode_id]
        try:
            arrays = read_episode(path, self.features)
        except FileNotFoundError:
            # A DatasetError (not FileNotFoundError) so that, raised in a DataLoader worker, it
            # still reads as one line (see DatasetError).
            raise DatasetError(
                f"episode file {path} (episode {episode_id!r} of {self.root / INFO_FILE}) "
                f"is missing; run `pcsg-bench dataset verify {self.root}`"
            ) from None
        n = int(entry["n_frames"])
        for name, arr in arrays.items():
            spec = self.schema[name]
            if arr.dtype != spec.np_dtype or arr.shape != (n, *spec.shape):
                raise DatasetError(
                    f"episode file {path}: feature {name!r} is {arr.dtype}{arr.shape}, info.json "
                    f"says {spec.dtype}{(n, *spec.shape)}"
                )
        if self.cache_episodes:
            self._cache[episode_id] = arrays
            while len(self._cache) > self.cache_episodes:
                self._cache.popitem(last=False)
        return arrays

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        ep, frame = self._locate(index)
        arrays = self.load_episode(self._entries[ep]["id"])
        # Copy the frame out of the cached episode so that callers may modify the tensors.
        return {name: torch.from_numpy(np.array(arrays[name][frame])) for name in self.features}

    def get_batch(self, indices: Sequence[int]) -> dict[str, torch.Tensor]:
        """The frames ``indices`` as one batch: each feature stacked along a new first axis.

        It equals ``default_collate([self[i] for i in indices])`` (the same values, dtypes and
        order), but each feature is gathered with one numpy indexing per episode instead of one
        copy per frame and a stack. :class:`FrameBatches` serves it to a ``DataLoader``.
        """
        rows: dict[int, list[int]] = {}  # episode -> positions in the batch
        frames: dict[int, list[int]] = {}  # episode -> its frame indices, in the same order
        for pos, index in enumerate(indices):
            ep, frame = self._locate(index)
            rows.setdefault(ep, []).append(pos)
            frames.setdefault(ep, []).append(frame)
        episodes = {ep: self.load_episode(self._entries[ep]["id"]) for ep in rows}
        batch = {}
        for name in self.features:
            first = episodes[next(iter(rows))][name]
            out = np.empty((len(indices), *first.shape[1:]), dtype=first.dtype)
            for ep, positions in rows.items():
                out[positions] = episodes[ep][name][frames[ep]]
            batch[name] = torch.from_numpy(out)
        return batch

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_cache"] = OrderedDict()  # decoded episodes are per process, not shipped
        return state

    def __repr__(self) -> str:
        return (
            f"DrivingDataset({str(self.root)!r}, episodes={len(self._entries)}, frames={len(self)}, "
            f"features={len(self.features)})"
        )


class FrameBatches(Dataset):
    """A :class:`DrivingDataset` indexed by batches: item ``indices`` (a list of frame indices)
    is :meth:`DrivingDataset.get_batch` of them.

    For a ``DataLoader`` that draws whole batches from a batch sampler::

        DataLoader(FrameBatches(dataset), sampler=batch_sampler, batch_size=None)

    Each batch (in a worker, with ``num_workers`` > 0) is then gathered feature by feature
    instead of frame by frame.
    """

    def __init__(self, dataset: DrivingDataset) -> None:
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, indices: Sequence[int]) -> dict[str, torch.Tensor]:
        return self.dataset.get_batch(indices)
