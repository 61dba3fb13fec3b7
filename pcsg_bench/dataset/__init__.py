"""The pcsg-bench dataset format: schema, writer, reader, index and the PyTorch ``Dataset``.

A dataset directory (format version 2; version-1 datasets, which predate the extra labels, are
still read) holds:

* ``collection.json``: the fixed parameters (env id, sensor preset, fps, feature schema, expert
  version, collection config, whether the optional extra labels ``depth``, ``boxes``,
  ``density_map`` and ``is_junction`` are recorded: ``extra_labels``), written when the
  directory is created and checked on reopen.
* ``episodes/<id>.npz``: one compressed archive per episode, one ``<feature>.npy`` member per
  feature with the frames along axis 0, plus ``__meta__.npy`` (the episode metadata as UTF-8
  JSON). Written atomically; no pickle anywhere.
* ``info.json``: the index (format, env id, preset, fps, ``extra_labels``, features name ->
  dtype/shape/classes, towns, routes, seeds, expert version, config, per-episode metadata sorted
  by id, dropped episodes, totals including flagged episodes whose expert committed an
  infraction).
* ``stats.json``: training statistics (moments of measurements, target point, waypoints,
  control, rgb and lidar channels; class histograms of segmentation, traffic light, stop sign,
  command; hazard rates; stop-line presence; with the extra labels also per-row depth moments,
  density-map channel moments and the junction histogram).

:func:`verify_dataset` checks all of them (every episode decoded) without writing anything.

``info.json`` and ``stats.json`` hold no wall-clock time: the same episodes give byte-identical
files however the collection was interrupted, resumed or parallelised. See
:mod:`pcsg_bench.dataset.storage` for the crash-safety protocol.

:class:`DrivingDataset` is imported lazily so that collection workers, which only write, do not
pay for importing torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pcsg_bench.dataset.index import (
    dataset_info,
    load_dataset_info,
    load_dataset_stats,
    rebuild_info,
    split_by_town,
)
from pcsg_bench.dataset.schema import (
    COMMANDS,
    EXTRA_LABELS,
    HAZARDS,
    SEG_CLASSES,
    STOP_SIGN_STATES,
    TRAFFIC_LIGHT_STATES,
    FeatureSpec,
    dataset_features,
    stack_frames,
    validate_frames,
)
from pcsg_bench.dataset.storage import (
    FORMAT_VERSION,
    DatasetError,
    read_episode,
    read_episode_record,
)
from pcsg_bench.dataset.verify import Problem, VerifyReport, verify_dataset
from pcsg_bench.dataset.writer import DatasetWriter, EncodedEpisode, encode_episode

if TYPE_CHECKING:
    from pcsg_bench.dataset.torch_dataset import DrivingDataset, FrameInfo

__all__ = [
    "COMMANDS",
    "EXTRA_LABELS",
    "FORMAT_VERSION",
    "HAZARDS",
    "SEG_CLASSES",
    "STOP_SIGN_STATES",
    "TRAFFIC_LIGHT_STATES",
    "DatasetError",
    "DatasetWriter",
    "DrivingDataset",
    "EncodedEpisode",
    "FeatureSpec",
    "FrameInfo",
    "Problem",
    "VerifyReport",
    "dataset_features",
    "dataset_info",
    "encode_episode",
    "load_dataset_info",
    "load_dataset_stats",
    "read_episode",
    "read_episode_record",
    "rebuild_info",
    "split_by_town",
    "stack_frames",
    "validate_frames",
    "verify_dataset",
]


def __getattr__(name: str) -> object:
    if name in ("DrivingDataset", "FrameInfo"):
        from pcsg_bench.dataset import torch_dataset

        return getattr(torch_dataset, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
