"""Training P-CSG and LateFusion on a pcsg-bench dataset: one readable loop, no framework.

``pcsg-bench train`` calls :func:`train` with a :class:`TrainConfig`. Top to bottom, a run:

1. validates the config, opens the dataset (``info.json``) and checks that its sensor preset is
   the model preset's and that it has every feature the loss needs;
2. splits the episodes BY TOWN into training and validation sets (``val_towns``; default: the
   last town in alphabetical order, so no town is seen in both);
3. builds the model config from the preset (``PCSGConfig.small()``/``.paper()`` or the
   ``LateFusionConfig`` ones) with the ablation switches (``no_csg``, ``no_penalty``, λ) and
   the network from ``torch.manual_seed(seed)``;
4. for each epoch: trains with AdamW on shuffled batches (tqdm progress bar), validates
   (waypoint L1, traffic-light and stop-sign accuracy, mean penalties, loss terms), adds the
   epoch's record to ``metrics.jsonl``, redraws ``loss_curve.png`` and saves the checkpoints.

Run directory ``out``::

    train_config.json   the TrainConfig, the split (towns, episode ids) and the model config
    metrics.jsonl       one JSON object per finished epoch (keys: :data:`METRIC_KEYS`)
    tb/                 the same per epoch as TensorBoard scalars (``tensorboard --logdir RUN/tb``)
    loss_curve.png      training/validation loss and validation waypoint L1 per epoch
    best/               checkpoint of the epoch with the best ``best_metric`` (config.json + model.pt)
    eval/epoch-NNNN/    closed-loop evaluations (``eval_every``; :mod:`~pcsg_bench.agents.closed_loop_eval`)
    last/               checkpoint of the last finished epoch
    training_state.pt   everything ``resume`` needs: weights, optimizer, epoch, best so far, history

Every file is written atomically (temporary file in the same directory, then ``os.replace``), so
an interrupted run leaves the files of its last finished epoch. ``training_state.pt`` is one
self-contained file (it repeats the weights), so a crash between two writes can never pair the
weights of one epoch with the optimizer of another; it is written last.

Determinism: the weights are initialised after ``torch.manual_seed(seed)``; epoch ``e`` draws its
shuffle from ``numpy.random.default_rng([seed, e])`` and re-seeds torch with a value derived from
``(seed, e)`` (for any stochastic layer), so an epoch's computation depends only on the weights
and optimizer state it starts from. Hence the same config gives bit-identical weights, and a run
resumed after epoch ``k`` equals an uninterrupted one (same thread count, same machine; under DDP
also the same number of processes; with another number the weights agree to float32 rounding). A run
interrupted mid-epoch resumes from the start of that epoch; one interrupted in its first epoch
(``train_config.json`` written, no ``training_state.pt`` yet) restarts from scratch on resume,
once its recorded config and split are checked against the new ones.

While it runs, a training run holds the exclusive lock of ``out``
(:func:`~pcsg_bench.core.locks.output_lock`): a second run into the same directory fails at once.

Shuffling: :class:`DrivingDataset` decodes whole episodes (compressed ``.npz``) through an LRU cache,
so a uniform shuffle over a large dataset would decode an episode for nearly every frame.
:class:`EpisodePoolSampler` instead shuffles the episode order, takes ``shuffle_pool`` episodes
at a time and shuffles all their frames together: each episode is decoded once per epoch (per
DataLoader worker) and every batch mixes frames of ``shuffle_pool`` episodes.

DDP (``torchrun ... -m pcsg_bench.cli train`` or ``pcsg-bench train --ddp N``): every process is
one rank (:mod:`~pcsg_bench.agents.distributed`: gloo on the CPU, NCCL on ``cuda:LOCAL_RANK``)
and the run computes what one process computes on the same batches:

* ``batch_size`` is the global (effective) batch; :class:`ShardedBatchSampler` gives each of the
  N ranks ``batch_size / N`` frames of each single-process batch (it must divide), so the
  learning rate and the maths do not depend on N, and a run can be resumed with another N.
* DDP averages the ranks' gradients: each rank's loss is the mean over its frames, weighted for
  an uneven short last batch (``share_weight``; a last batch with fewer frames than ranks is
  dropped). That is the gradient of the batch mean for the per-frame means (waypoint L1,
  light and stop cross-entropies, alignment MSE, penalties, depth). Terms normalised by a
  count over the batch are normalised per rank instead: the class-weighted segmentation
  cross-entropy (divided by the batch's total class weight), TransFuser+'s detection losses
  (by its box count) and InterFuser's density attributes (by its occupied cells). They differ
  from one process's by a reweighting of frames, not in expectation; with uniform class weights
  the P-CSG loss is exactly the one-process loss.
* Batch norm is synchronised (:func:`~pcsg_bench.agents.sync_batch_norm.convert_sync_batch_norm`:
  torch's ``SyncBatchNorm`` on CUDA, ``CPUSyncBatchNorm`` on the CPU), so the statistics and the
  running averages are those of the global batch; ``sync_batch_norm=False`` (faster on the CPU)
  normalises each rank's share with its own statistics and keeps rank 0's running averages.
* The weights are equal on every rank: built from the same seed and state, broadcast by DDP.
  Stochastic layers (TransFuser's dropout) draw their own masks per rank.
* Rank 0 alone holds the lock and writes the run directory (every rank reads the dataset, which
  must be on a filesystem every node sees), shows progress and logs; validation is sharded and
  the epoch's sums of all ranks are added; every rank takes rank 0's epoch record, so all agree
  on ``is_best``. ``world_size`` is recorded in each record, ``train_config.json`` and the state;
  ``train_samples_per_s`` is over all ranks (samples / the slowest rank's time).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import logging
import math
import os
import random
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Sampler, SequentialSampler
from tqdm import tqdm

from pcsg_bench.agents.brake_head import BrakeCounts
from pcsg_bench.agents.checkpoint import load_checkpoint, read_checkpoint_config, save_checkpoint
from pcsg_bench.agents.closed_loop_eval import EVAL_KEYS, Evaluator, eval_due, evaluate_epoch
from pcsg_bench.agents.ddp_launch import launch_local
from pcsg_bench.agents.distributed import Ranks, process_group, rank_env, resolve_device
from pcsg_bench.agents.light_recall import LightRecall
from pcsg_bench.agents.model_config import ModelConfig
from pcsg_bench.agents.model_kinds import ModelKind, get_model_kind
from pcsg_bench.agents.precision import resolve_precision
from pcsg_bench.agents.sharded_batches import ShardedBatchSampler
from pcsg_bench.agents.sync_batch_norm import convert_sync_batch_norm
from pcsg_bench.agents.train_config import TrainConfig, build_model_config  # also re-exported
from pcsg_bench.agents.training_log import TensorBoardLog
from pcsg_bench.agents.turn_frames import (
    WAYPOINT_WEIGHT,
    StandingDecisions,
    TurnL1,
    waypoint_weights,
)
from pcsg_bench.core.atomic import atomic_write_bytes
from pcsg_bench.core.locks import output_lock
from pcsg_bench.core.resume_note import note_nothing_to_resume
from pcsg_bench.dataset import load_dataset_info, split_by_town
from pcsg_bench.dataset.schema import EXTRA_LABELS
from pcsg_bench.dataset.torch_dataset import DrivingDataset, FrameBatches
from pcsg_bench.dataset.verify import check_before_training
from pcsg_bench.envs.sensors import get_sensor_preset

__all__ = [
    "METRIC_KEYS",
    "EpisodePoolSampler",
    "TrainConfig",
    "build_model_config",
    "default_val_towns",
    "precision_forward",
    "train",
]

TRAIN_CONFIG_FILE = "train_config.json"
log = logging.getLogger(__name__)
METRICS_FILE = "metrics.jsonl"
CURVE_FILE = "loss_curve.png"
STATE_FILE = "training_state.pt"
BEST_DIR = "best"
LAST_DIR = "last"
STATE_FORMAT_VERSION = 1

#: Observation features every model reads.
OBS_FEATURES = ("rgb", "lidar_bev", "measurements", "target_point")

#: Keys of every ``metrics.jsonl`` record (values are None where not defined, e.g. light accuracy
#: of LateFusion, which has no light head, or validation metrics without a validation set).
METRIC_KEYS = (
    "epoch",
    "lr",
    "world_size",
    "train_samples",
    "train_time_s",
    "train_samples_per_s",
    "train_loss",
    "train_waypoint_l1",
    "train_penalty_red_light",
    "train_penalty_stop_sign",
    "train_penalty_speed",
    "train_waypoint_l1_turn",
    "train_waypoint_l1_straight",
    "train_turn_frames",
    "train_terms",
    "val_samples",
    "val_loss",
    "val_waypoint_l1",
    "val_waypoint_l1_turn",
    "val_waypoint_l1_straight",
    "val_turn_frames",
    "val_start_recall",
    "val_stay_recall",
    "val_start_frames",
    "val_light_accuracy",
    "val_light_red_recall",
    "val_light_green_recall",
    "val_stop_accuracy",
    "val_brake_precision",
    "val_brake_recall",
    "val_penalty_red_light",
    "val_penalty_stop_sign",
    "val_penalty_speed",
    "val_terms",
    *EVAL_KEYS,
    "best_value",
    "is_best",
)

#: Config fields that may differ between a run and its resumption: ``epochs`` (how a finished
#: run is extended), where the files are (the split's episode ids are checked instead of the
#: dataset path), and settings that do not change the data or the maths (``threads``, the
#: device and the number of DDP processes change only the last bits of float sums: a bit-exact
#: resume needs the same ones).
RESUMABLE_CHANGES = (
    "epochs",
    "resume",
    "num_workers",
    "progress",
    "eval_workers",
    "threads",
    "device",
    "ddp",
    "data",
    "out",
)


# ---------------------------------------------------------------------------------- helpers


def _json_text(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"


def _epoch_seed(seed: int, epoch: int, rank: int = 0) -> int:
    """A 63-bit torch seed that depends on (seed, epoch) only, and on the DDP rank if not 0."""
    entropy = [seed, epoch, 0x7C5] + ([rank] if rank else [])
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint64)[0] >> 1)


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def default_val_towns(towns: Sequence[str]) -> tuple[str, ...]:
    """The default validation split: the last town in alphabetical order.

    Raises:
        ValueError: If there are fewer than two towns (a by-town split is impossible).
    """
    towns = sorted(set(towns))
    if len(towns) < 2:
        raise ValueError(
            f"the dataset has {len(towns)} town(s) {towns}: the default train/validation split "
            "holds out one town and needs at least two. Record more towns, or pass "
            "val_towns=() (--val-towns with no names) to train without validation"
        )
    return (towns[-1],)


def _check_dataset_preset(info: dict, model_config: Any, root: str) -> None:
    """Raise ValueError if the dataset's sensor preset is not the model's."""
    recorded = info.get("sensor_preset")
    name = recorded.get("name") if isinstance(recorded, Mapping) else recorded
    want = get_sensor_preset(model_config.sensor_preset)
    if name != want.name:
        raise ValueError(
            f"dataset {root} was recorded with sensor preset {name!r} but the model preset needs "
            f"{want.name!r} sensors; train with --preset {name} or record a {want.name!r} dataset"
        )
    if isinstance(recorded, Mapping):
        diff = sorted(k for k, v in want.to_dict().items() if recorded.get(k) != v)
        if diff:
            raise ValueError(
                f"dataset {root}: sensor preset {name!r} differs from this version's in {diff} "
                f"(dataset { ({k: recorded.get(k) for k in diff}) }, "
                f"now { ({k: want.to_dict()[k] for k in diff}) })"
            )


def _needed_features(model_config: ModelConfig) -> list[str]:
    """The dataset features a run reads: the observations and the labels of the model's loss."""
    return [*OBS_FEATURES, *model_config.label_features()]


class EpisodePoolSampler(Sampler[int]):
    """Shuffles frames within pools of episodes, so each episode is decoded once per epoch.

    Each epoch: permute the episodes, cut the permutation into consecutive pools of
    ``pool_episodes`` episodes, and yield every frame of each pool in a random order. All
    randomness comes from ``numpy.random.default_rng([seed, epoch])``: the order is a pure
    function of ``(seed, epoch)`` (call :meth:`set_epoch` before iterating).

    Args:
        episode_frames: Global frame indices of each episode (``DrivingDataset.episode_frames``).
        pool_episodes: Episodes shuffled together (>= 1).
        seed: Seed of the shuffle.
    """

    def __init__(self, episode_frames: Sequence[range], pool_episodes: int, seed: int) -> None:
        if pool_episodes < 1:
            raise ValueError(f"pool_episodes must be >= 1, got {pool_episodes}")
        self.episode_frames = [np.asarray(r, dtype=np.int64) for r in episode_frames]
        self.pool_episodes = int(pool_episodes)
        self.seed = int(seed)
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Select the epoch whose order :meth:`__iter__` yields."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return int(sum(len(r) for r in self.episode_frames))

    def __iter__(self) -> Iterator[int]:
        rng = np.random.default_rng([self.seed, self.epoch])
        order = rng.permutation(len(self.episode_frames))
        for start in range(0, len(order), self.pool_episodes):
            pool = [self.episode_frames[k] for k in order[start : start + self.pool_episodes]]
            frames = np.concatenate(pool) if pool else np.zeros(0, dtype=np.int64)
            yield from rng.permutation(frames).tolist()


def _worker_init(worker_id: int) -> None:
    """Seed a DataLoader worker's Python and numpy RNGs from its torch seed; one thread each."""
    seed = torch.initial_seed() % 2**32
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - legacy global RNG of third-party code in the worker
    torch.set_num_threads(1)


def _make_loader(
    dataset: Any, config: TrainConfig, order: Sampler[int], ranks: Ranks, lockstep: bool
) -> DataLoader:
    """Batches of this rank's share of every global batch of ``order`` (all of it, alone)."""
    batches = ShardedBatchSampler(
        order, config.batch_size, ranks.rank, ranks.world_size, lockstep=lockstep
    )
    return DataLoader(
        FrameBatches(dataset),  # a batch gathered feature by feature, not frame by frame
        sampler=batches,
        batch_size=None,
        num_workers=config.num_workers,
        worker_init_fn=_worker_init if config.num_workers else None,
        generator=torch.Generator().manual_seed(config.seed),
        persistent_workers=config.num_workers > 0,
        pin_memory=ranks.device.type == "cuda",
    )


def _to_device(batch: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """The batch's tensors on ``device`` (the CPU batch itself on the CPU)."""
    if device.type == "cpu":
        return batch
    return {
        k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v
        for k, v in batch.items()
    }


def precision_forward(
    net: nn.Module, batch: dict[str, Any], precision: str
) -> dict[str, torch.Tensor]:
    """The network's outputs on ``batch``, float32 whatever ``precision`` ran the forward pass.

    Under "bf16" the forward runs in bfloat16 autocast; its outputs are cast back so the loss
    (L1, penalties, cross-entropies) is always summed in float32.
    """
    device_type = next(net.parameters()).device.type
    with torch.autocast(device_type, dtype=torch.bfloat16, enabled=precision == "bf16"):
        out = net(batch)
    if precision == "fp32":
        return out
    return {k: v.float() if v.is_floating_point() else v for k, v in out.items()}


class _Mean:
    """Sample-weighted running means of named floats."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.n = 0

    def add(self, values: Mapping[str, float], n: int) -> None:
        for k, v in values.items():
            self.sums[k] = self.sums.get(k, 0.0) + float(v) * n
        self.n += n

    def means(self) -> dict[str, float]:
        return {k: s / self.n for k, s in self.sums.items()} if self.n else {}

    @classmethod
    def merged(cls, parts: Sequence[_Mean]) -> _Mean:
        """The means over all ``parts`` (the ranks' sums added in rank order)."""
        total = cls()
        for part in parts:
            for k, v in part.sums.items():
                total.sums[k] = total.sums.get(k, 0.0) + v
            total.n += part.n
        return total


def _validate(
    run: _Run,
    loader: DataLoader | None,
    has_heads: bool,
    progress: bool,
    ranks: Ranks,
    config: TrainConfig,
) -> dict[str, Any]:
    """Validation metrics over ``loader`` (eval mode, no gradients); ``None`` without one.

    Each rank validates its share of the frames with the unwrapped model (eval-mode batch
    norm uses the running statistics: no collective per batch, so the ranks may take different
    numbers of batches); the sums of all ranks are added once at the end.
    """
    if loader is None:
        return {**{k: None for k in METRIC_KEYS if k.startswith("val_")}, "val_samples": 0}
    model, loss_fn = run.model, run.loss_fn
    model.eval()
    terms, turns, starts = _Mean(), TurnL1(config.turn_threshold), StandingDecisions()
    lights, stop_ok, brakes = LightRecall(), 0, BrakeCounts()
    threshold = getattr(getattr(model, "config", None), "brake_threshold", None)
    with torch.no_grad():
        for batch in tqdm(loader, desc="  validate", leave=False, disable=not progress):
            batch = _to_device(batch, ranks.device)
            out = precision_forward(model, batch, config.precision)
            _, t = loss_fn(out, batch)  # unweighted: validation reports the plain mean L1
            n = int(batch["rgb"].shape[0])
            terms.add(t, n)
            turns.add(out["waypoints"], batch["waypoints"])
            starts.add(out["waypoints"], batch["waypoints"], batch["measurements"][:, 0])
            if has_heads:
                lights.add(out["traffic_light"], batch["traffic_light"])
                stop_ok += int((out["stop_sign"].argmax(1) == batch["stop_sign"].long()).sum())
            if "brake" in out:
                brakes.add(out["brake"], batch, threshold)
    parts = ranks.gather((terms, lights, stop_ok, turns, starts, brakes))
    terms = _Mean.merged([p[0] for p in parts])
    lights, stop_ok = LightRecall.merged([p[1] for p in parts]), sum(p[2] for p in parts)
    m = terms.means()
    n = terms.n
    return {
        "val_samples": n,
        "val_loss": m.get("total"),
        "val_waypoint_l1": m.get("waypoint_l1"),
        **TurnL1.merged([p[3] for p in parts]).metrics("val"),
        **StandingDecisions.merged([p[4] for p in parts]).metrics("val"),
        "val_light_accuracy": lights.accuracy() if has_heads else None,
        **lights.metrics("val"),
        "val_stop_accuracy": stop_ok / n if has_heads and n else None,
        **BrakeCounts.merged([p[5] for p in parts]).metrics("val"),
        "val_penalty_red_light": m.get("penalty_red_light"),
        "val_penalty_stop_sign": m.get("penalty_stop_sign"),
        "val_penalty_speed": m.get("penalty_speed"),
        "val_terms": m or None,
    }


def _plot_curves(history: list[dict], path: Path) -> None:
    """Draw the loss curves to ``path`` (PNG) with matplotlib's Agg canvas (headless, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    epochs = [r["epoch"] for r in history]
    fig = Figure(figsize=(9, 3.6), dpi=100)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(epochs, [r["train_loss"] for r in history], "o-", label="train")
    val = [(r["epoch"], r["val_loss"]) for r in history if r["val_loss"] is not None]
    if val:
        ax1.plot(*zip(*val, strict=True), "s-", label="validation")
    ax1.set(xlabel="epoch", ylabel="total loss", title="loss")
    ax1.legend()
    ax2.plot(epochs, [r["train_waypoint_l1"] for r in history], "o-", label="train")
    val = [(r["epoch"], r["val_waypoint_l1"]) for r in history if r["val_waypoint_l1"] is not None]
    if val:
        ax2.plot(*zip(*val, strict=True), "s-", label="validation")
    ax2.set(xlabel="epoch", ylabel="waypoint L1 [m]", title="waypoint L1")
    ax2.legend()
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def _load_state(path: Path) -> dict:
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types (pickle, zip, runtime) for bad files
        raise ValueError(f"corrupt training state {path}: {e}") from e
    if not isinstance(state, dict) or state.get("format_version") != STATE_FORMAT_VERSION:
        raise ValueError(
            f"training state {path} is not a version-{STATE_FORMAT_VERSION} pcsg-bench state"
        )
    return state


def _field_defaults() -> dict[str, Any]:
    """TrainConfig's default of each field that has one, as ``to_dict`` writes it (JSON types)."""
    defaults = {}
    for f in dataclasses.fields(TrainConfig):
        if f.default is not dataclasses.MISSING:
            defaults[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            defaults[f.name] = f.default_factory()
    return json.loads(json.dumps(defaults))


def _config_differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    # A field the recorded config lacks was added after the run started: the run had its
    # default (e.g. ``eval_every`` = 0 for a run older than closed-loop selection).
    old = {**_field_defaults(), **old}
    return [
        f"{k} (run has {old.get(k)!r}, now {new.get(k)!r})"
        for k in sorted(set(old) | set(new))
        if k not in RESUMABLE_CHANGES and old.get(k) != new.get(k)
    ]


# ------------------------------------------------------------------------------- the loop


def train(config: TrainConfig, evaluator: Evaluator | None = None) -> Path:
    """Train a model as described in the module docstring.

    With ``config.ddp`` = N > 1 it starts N local DDP processes (:func:`launch_local`) and waits
    for them; started by torchrun, this process is one rank of torchrun's run.

    Args:
        config: The run's parameters.
        evaluator: What drives the epochs' models when ``config.eval_every`` is set
            (:mod:`pcsg_bench.agents.closed_loop_eval`; ``pcsg-bench train`` passes
            ``CheckpointEvaluator.from_train_config(config)``); rank 0 alone calls it.

    Returns:
        The best checkpoint directory ``<out>/best`` (load it with ``load_checkpoint`` or drive
        it with ``PCSGAgent``).

    Raises:
        FileNotFoundError: The dataset directory (or its ``info.json``) is missing, or ``resume``
            is set but ``out`` holds no run at all (paths named).
        OutputLockedError: Another run is writing into ``out``.
        DatasetError: The dataset index or an episode file is corrupt (file named).
        ValueError: Sensor preset mismatch, missing features, a bad split, an existing run in
            ``out`` without ``resume``, a resume whose config or split differs, a non-finite
            loss, an unavailable device, or ``ddp`` > 1 under torchrun.
    """
    config = dataclasses.replace(
        config, precision=resolve_precision(config.precision, config.device)
    )
    if config.eval_every and evaluator is None:
        raise ValueError(
            "TrainConfig.eval_every needs an evaluator that drives the checkpoints: pass "
            "pcsg_bench.leaderboard.checkpoint_eval.CheckpointEvaluator.from_train_config(config)"
        )
    if config.ddp == 1:
        return _train_process(config, evaluator)
    if rank_env() is not None:
        raise ValueError(
            f"ddp = {config.ddp} starts its own processes, but this one was started by torchrun "
            "(WORLD_SIZE is set): leave --ddp out; torchrun's --nproc_per_node sets the processes"
        )
    _check_ddp_devices(config)
    launch_local(_train_process, config.ddp, (config, evaluator))
    return Path(config.out) / BEST_DIR


def _check_ddp_devices(config: TrainConfig) -> None:
    """Fail before starting ``config.ddp`` processes that the device cannot hold."""
    resolve_device(config.device)
    if config.device == "cuda" and torch.cuda.device_count() < config.ddp:
        raise ValueError(
            f"--ddp {config.ddp} with --device cuda needs {config.ddp} GPUs, this machine has "
            f"{torch.cuda.device_count()}"
        )


def _train_process(config: TrainConfig, evaluator: Evaluator | None = None) -> Path:
    """One process of a run (the only one, or one DDP rank): threads, process group, lock."""
    env = rank_env()
    world = 1 if env is None else env.world_size
    if config.batch_size % world:
        raise ValueError(
            f"batch_size {config.batch_size} (the batch over all processes) must be divisible "
            f"by the {world} DDP processes"
        )
    threads = config.threads
    if threads is None and config.ddp > 1:
        # The local launcher shares this machine's cores (torchrun sets OMP_NUM_THREADS=1).
        threads = max(1, len(os.sched_getaffinity(0)) // config.ddp)
    old_threads = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        with process_group(env, config.device) as ranks:
            lock = output_lock(config.out, "training run") if ranks.is_main else None
            with lock or contextlib.nullcontext():
                return _train(config, ranks, evaluator)
    finally:
        torch.set_num_threads(old_threads)


def _train(config: TrainConfig, ranks: Ranks, evaluator: Evaluator | None = None) -> Path:
    """The body of :func:`train`, top to bottom (the caller manages threads, group and lock)."""
    out = Path(config.out)
    kind = get_model_kind(config.agent)
    # -- 1. dataset and split ---------------------------------------------------------------
    data = _open_dataset(config, kind)
    # -- 2. run directory: fresh or resumed (rank 0 alone writes it) ------------------------
    resumed = _check_run_directory(config, out, data.split)
    if ranks.is_main:
        out.mkdir(parents=True, exist_ok=True)
        description = _run_description(config, data, ranks.world_size)
        atomic_write_bytes(out / TRAIN_CONFIG_FILE, _json_text(description).encode())
    train_set, val_set = _frame_datasets(config, data)
    # -- 3. model, loss, optimizer ----------------------------------------------------------
    run = _build_run(config, kind, data.model_config, resumed, ranks)
    sampler = EpisodePoolSampler(
        [train_set.episode_frames(e) for e in train_set.episode_ids],
        config.shuffle_pool,
        config.seed,
    )
    train_loader = _make_loader(train_set, config, sampler, ranks, lockstep=True)
    val_loader = (
        _make_loader(val_set, config, SequentialSampler(val_set), ranks, lockstep=False)
        if val_set is not None
        else None
    )
    meta_base = _checkpoint_metadata(config, data)
    progress = config.progress and ranks.is_main
    # -- 4. epochs --------------------------------------------------------------------------
    with TensorBoardLog(out) if ranks.is_main else contextlib.nullcontext() as tb:
        for epoch in range(run.start_epoch, config.epochs + 1):
            train_loader.sampler.set_epoch(epoch)
            torch.manual_seed(_epoch_seed(config.seed, epoch, ranks.rank))
            record: dict[str, Any] = {"epoch": epoch, "lr": config.lr}
            record["world_size"] = ranks.world_size
            record.update(_train_epoch(run, train_loader, epoch, config, ranks))
            record.update(_validate(run, val_loader, kind.has_heads, progress, ranks, config))
            record.update(dict.fromkeys(EVAL_KEYS))
            if ranks.is_main and evaluator is not None and eval_due(config, epoch):
                meta = {**meta_base, "epoch": epoch}
                record.update(
                    evaluate_epoch(evaluator, run.model, data.model_config, meta, out, epoch)
                )
            # Every rank takes rank 0's record, so all agree on is_best and the best so far.
            record = ranks.from_main(record)
            record = run.add_record(
                record, *_selection_value(record, config, val_loader is not None)
            )
            if ranks.is_main:
                _write_epoch(out, run, data, {**meta_base, "epoch": epoch, "metrics": record}, tb)
                _save_state(out / STATE_FILE, run, epoch, config, data.split, ranks.world_size)
            run.model.train()
            if progress:
                _log_epoch(record, config.epochs)
    if ranks.is_main and not (out / BEST_DIR / "config.json").is_file():
        # Only possible when every epoch's metric was non-finite or the run was already done.
        raise ValueError(f"run {out} has no best checkpoint (no epoch gave a finite metric)")
    return out / BEST_DIR


def _write_epoch(out: Path, run: _Run, data: _Data, metadata: dict[str, Any], tb: Any) -> None:
    """The outputs of a finished epoch but the training state (which goes last, so that after a
    crash anywhere in here the resume redoes this epoch and rewrites every file identically)."""
    metadata["best_epoch"] = run.best_epoch
    if metadata["metrics"]["is_best"]:
        save_checkpoint(out / BEST_DIR, run.model, data.model_config, metadata)
    save_checkpoint(out / LAST_DIR, run.model, data.model_config, metadata)
    _write_metrics(out / METRICS_FILE, run.history)
    tb.add(metadata["metrics"])
    _plot_curves(run.history, out / CURVE_FILE)


# -------------------------------------------------------------------------- steps of the loop


@dataclass(frozen=True)
class _Data:
    """The dataset of a run: its index, the model config it is checked against, the split."""

    info: dict[str, Any]
    model_config: ModelConfig
    features: list[str]
    split: dict[str, list[str]]


@dataclass
class _Run:
    """What the epochs update: the network, its loss and optimizer, the finished epochs.

    ``net`` is what trains: the model itself, or under DDP its ``DistributedDataParallel``
    wrapper (which averages the gradients); ``model`` is what validates and is saved.
    """

    model: nn.Module
    net: nn.Module
    loss_fn: Callable
    optimizer: torch.optim.Optimizer
    history: list[dict] = field(default_factory=list)
    start_epoch: int = 1
    best_value: float = math.inf
    best_epoch: int = 0

    def add_record(
        self, record: dict[str, Any], value: float | None, sign: float = 1.0
    ) -> dict[str, Any]:
        """Mark the epoch best if ``value`` improves on the best so far; keep its record.

        Args:
            record: The epoch's metrics.
            value: Its selection value, lower is better (None: this epoch cannot be best).
            sign: ``value`` times ``sign`` is the metric reported as ``best_value`` (-1 for a
                driving score, selected as its negative).

        Returns:
            The record with ``best_value`` and ``is_best``, keys in :data:`METRIC_KEYS` order.
        """
        is_best = value is not None and math.isfinite(value) and value < self.best_value
        if is_best:
            self.best_value, self.best_epoch = float(value), record["epoch"]
        best = _finite_or_none(self.best_value)
        record["best_value"] = None if best is None else sign * best
        record["is_best"] = bool(is_best)
        record = {k: record[k] for k in METRIC_KEYS}
        self.history.append(record)
        return record


def _selection_value(
    record: Mapping[str, Any], config: TrainConfig, validates: bool
) -> tuple[float | None, float]:
    """The epoch's value of ``best_metric`` as lower-is-better, and the sign that reports it."""
    if config.best_metric == "driving_score":
        ds = record["eval_driving_score"]  # None where the epoch was not evaluated
        return (None if ds is None else -float(ds)), -1.0
    source = "val" if validates else "train"
    return record[f"{source}_{config.best_metric}"], 1.0


def _open_dataset(config: TrainConfig, kind: ModelKind) -> _Data:
    """Check the dataset against the model config and split its episodes by town."""
    info = load_dataset_info(config.data)  # FileNotFoundError / DatasetError naming the path
    model_config = build_model_config(config)
    _check_dataset_preset(info, model_config, config.data)
    features = _needed_features(model_config)
    missing = sorted(set(features) - set(info["features"]))
    if missing:
        hint = ""
        if set(missing) & set(EXTRA_LABELS):
            hint = f"; record them with: pcsg-bench collect --extra-labels (the {kind.title} loss reads them)"
        raise ValueError(
            f"dataset {config.data} lacks feature(s) {missing} needed for training{hint}"
        )
    if config.exclude_flagged:
        # The expert's failures only: an on-policy episode's infractions are the learner's,
        # labelled by the expert with how to avoid them (what relabelling is for).
        kept = [e for e in info["episodes"] if not e.get("flagged") or "policy" in e]
        info = {**info, "episodes": kept}
    if not info["episodes"]:
        raise ValueError(f"dataset {config.data} has no episodes to train on")
    check_before_training(config.data, info, features)  # before the run writes anything
    towns = sorted({e["town"] for e in info["episodes"]})
    val_towns = default_val_towns(towns) if config.val_towns is None else config.val_towns
    if val_towns:
        train_ids, val_ids = split_by_town(info, val_towns)
    else:
        train_ids, val_ids = sorted(e["id"] for e in info["episodes"]), []
    split = {
        "train_towns": [t for t in towns if t not in val_towns],
        "val_towns": list(val_towns),
        "train_episodes": train_ids,
        "val_episodes": val_ids,
    }
    return _Data(info, model_config, features, split)


def _check_run_directory(config: TrainConfig, out: Path, split: dict) -> dict | None:
    """The training state to resume from (``None`` for a fresh run), checked against ``config``."""
    state_path = out / STATE_FILE
    if not config.resume:
        if state_path.exists() or (out / LAST_DIR).exists():
            raise ValueError(
                f"run directory {out} already holds a training run; pass resume=True (--resume) "
                "to continue it, or choose another output directory"
            )
        return None
    if not state_path.is_file():
        _check_unfinished_first_epoch(config, out, split)
        return None  # killed in epoch 1: nothing to keep, the run starts again
    resumed = _load_state(state_path)
    _check_same_run(config, out, resumed["train_config"], resumed["split"], split)
    return resumed


def _check_unfinished_first_epoch(config: TrainConfig, out: Path, split: dict) -> None:
    """A run directory without a training state: a run killed in epoch 1 may restart.

    ``out`` without any run (no ``train_config.json`` either) starts a new run, with a note.

    Raises:
        ValueError: Its ``train_config.json`` is unreadable, or of another config or split.
    """
    description = out / TRAIN_CONFIG_FILE
    if not description.is_file():
        note_nothing_to_resume(out, "training run", f"no {STATE_FILE} or {TRAIN_CONFIG_FILE}")
        return
    try:
        recorded = json.loads(description.read_text(encoding="utf-8"))
        old_config, old_split = dict(recorded["train"]), recorded["split"]
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"cannot resume {out}: {description} is unreadable ({e})") from e
    _check_same_run(config, out, old_config, old_split, split)


def _check_same_run(
    config: TrainConfig, out: Path, old_config: Mapping[str, Any], old_split: dict, split: dict
) -> None:
    """Refuse a resume whose config (but for :data:`RESUMABLE_CHANGES`) or split differs."""
    diff = _config_differences(old_config, config.to_dict())
    if diff:
        raise ValueError(f"cannot resume {out}: the config differs in {diff}")
    if old_split != split:
        raise ValueError(
            f"cannot resume {out}: dataset {config.data} gives another train/validation "
            "split (different episodes) than the run was started with"
        )


def _run_description(config: TrainConfig, data: _Data, world_size: int) -> dict[str, Any]:
    """The content of ``train_config.json`` (``world_size``: of the latest start or resume)."""
    return {
        "train": config.to_dict(),
        "world_size": world_size,
        "model_kind": config.agent,
        "model": data.model_config.to_dict(),
        "dataset": {
            "path": str(Path(config.data).resolve()),
            "env_id": data.info["env_id"],
            "expert_version": data.info.get("expert_version"),
            "sensor_preset": data.info["sensor_preset"],
        },
        "split": data.split,
    }


def _frame_datasets(
    config: TrainConfig, data: _Data
) -> tuple[DrivingDataset, DrivingDataset | None]:
    """The training and (if any) validation frames."""
    # The sampler reads one pool of episodes at a time, so caching a pool decodes each once.
    pool, features = config.shuffle_pool, data.features
    train_ids, val_ids = data.split["train_episodes"], data.split["val_episodes"]
    train_set = DrivingDataset(
        config.data, episodes=train_ids, features=features, cache_episodes=pool
    )
    val_set = (
        DrivingDataset(config.data, episodes=val_ids, features=features, cache_episodes=pool)
        if val_ids
        else None
    )
    if len(train_set) == 0:
        raise ValueError(f"dataset {config.data}: the training episodes hold no frames")
    return train_set, val_set


def _build_run(
    config: TrainConfig,
    kind: ModelKind,
    model_config: ModelConfig,
    resumed: dict | None,
    ranks: Ranks,
) -> _Run:
    """The network (initialised from ``config.seed``), loss and AdamW; restored on resume.

    Every rank builds the same network and reads the same training state; under DDP its
    batch norms are synchronised over the ranks and it is wrapped in
    ``DistributedDataParallel`` (which also broadcasts rank 0's weights at the start).
    """
    torch.manual_seed(config.seed)
    model = kind.model_cls(model_config)
    if ranks.distributed and config.sync_batch_norm:
        model = convert_sync_batch_norm(model, ranks.device, ranks.norm_group)
    model.to(ranks.device)  # before the optimizer, which holds the parameters
    loss_fn = kind.loss_cls(model_config)
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=config.lr, weight_decay=config.weight_decay
    )
    if resumed is not None:
        model.load_state_dict(resumed["model"], strict=True)
        optimizer.load_state_dict(resumed["optimizer"])  # moves the state to the parameters
    elif config.init is not None:
        _warm_start(model, config, kind, model_config)
    net = model
    if ranks.distributed:
        device_ids = [ranks.device] if ranks.device.type == "cuda" else None
        net = DistributedDataParallel(model, device_ids=device_ids)
    run = _Run(model, net, loss_fn, optimizer)
    if resumed is not None:
        run.history = json.loads(resumed["history"])
        run.start_epoch = int(resumed["epoch"]) + 1
        run.best_value, run.best_epoch = float(resumed["best_value"]), int(resumed["best_epoch"])
    return run


def _warm_start(
    model: nn.Module, config: TrainConfig, kind: ModelKind, model_config: ModelConfig
) -> None:
    """Start from the weights of ``config.init`` (a checkpoint of the same kind and config).

    A run that adds the brake head (``TrainConfig.brake_head``) may start from a checkpoint
    without one: every other weight loads and the head keeps its fresh initialisation.
    """
    init_kind, init_config, _meta = read_checkpoint_config(config.init)
    adds_head = (
        config.brake_head
        and not getattr(init_config, "brake_head", True)
        and dataclasses.replace(
            model_config,
            brake_head=False,
            w_brake=init_config.w_brake,
            brake_threshold=init_config.brake_threshold,
        )
        == init_config
    )
    if init_kind != kind.name or (init_config != model_config and not adds_head):
        raise ValueError(
            f"init checkpoint {config.init} is a {init_kind} model with another config than this "
            "run's; a warm start needs the same agent, preset and model options"
        )
    init_model, _config, _meta = load_checkpoint(config.init)
    missing, unexpected = model.load_state_dict(init_model.state_dict(), strict=not adds_head)
    if unexpected or any(not k.startswith("brake_head.") for k in missing):
        raise ValueError(  # only a non-strict load (adding the head) gets here with a mismatch
            f"init checkpoint {config.init}: weights {sorted(unexpected)} unexpected, "
            f"{sorted(missing)} missing"
        )


def _checkpoint_metadata(config: TrainConfig, data: _Data) -> dict[str, Any]:
    """The metadata every checkpoint of the run shares (the epoch's is added)."""
    return {
        "dataset": str(Path(config.data).resolve()),
        "sensor_preset": data.model_config.sensor_preset,
        "train_towns": data.split["train_towns"],
        "val_towns": data.split["val_towns"],
        "train": config.to_dict(),
        "best_metric": config.best_metric,
    }


def _train_epoch(
    run: _Run, loader: DataLoader, epoch: int, config: TrainConfig, ranks: Ranks
) -> dict[str, Any]:
    """One pass of AdamW steps over ``loader``: the ``train_*`` entries of the epoch's record.

    Under DDP each rank steps on its share of every global batch; its mean loss is weighted by
    :meth:`ShardedBatchSampler.share_weight` (1 but for an uneven last batch), so the gradient
    DDP averages is that of the global batch's mean loss. The sums of the reported terms, the
    samples and the slowest rank's time are taken over all ranks.

    Raises:
        ValueError: On a non-finite loss (epoch, batch and loss terms named).
    """
    run.model.train()
    batches: ShardedBatchSampler = loader.sampler
    global_sizes = batches.global_batch_sizes()
    terms, turns = _Mean(), TurnL1(config.turn_threshold)
    t0 = time.perf_counter()
    bar = tqdm(
        loader,
        desc=f"epoch {epoch}/{config.epochs}",
        unit="batch",
        leave=False,
        disable=not (config.progress and ranks.is_main),
    )
    for step, batch in enumerate(bar):
        batch = _to_device(batch, ranks.device)
        if config.turn_weight != 1.0 or config.start_weight != 1.0:
            batch[WAYPOINT_WEIGHT] = waypoint_weights(
                batch["waypoints"],
                config.turn_threshold,
                config.turn_weight,
                ranks.sum,
                speed=batch["measurements"][:, 0],
                start_weight=config.start_weight,
            )
        outputs = precision_forward(run.net, batch, config.precision)
        loss, t = run.loss_fn(outputs, batch)
        if not math.isfinite(t["total"]):
            raise ValueError(
                f"non-finite training loss {t['total']} at epoch {epoch}, batch {step} "
                f"(terms {t}); lower the learning rate or check the dataset"
            )
        n = int(batch["rgb"].shape[0])
        weight = batches.share_weight(global_sizes[step], n)
        run.optimizer.zero_grad(set_to_none=True)
        (loss if weight == 1.0 else loss * weight).backward()
        run.optimizer.step()
        terms.add(t, n)
        turns.add(outputs["waypoints"], batch["waypoints"])
        bar.set_postfix(loss=f"{t['total']:.3f}", l1=f"{t['waypoint_l1']:.3f}")
    parts = ranks.gather((terms, time.perf_counter() - t0, turns))
    terms = _Mean.merged([p[0] for p in parts])
    train_time = max(p[1] for p in parts)
    tm = terms.means()
    return {
        "train_samples": terms.n,
        "train_time_s": train_time,
        "train_samples_per_s": terms.n / train_time if train_time > 0 else None,
        "train_loss": tm["total"],
        "train_waypoint_l1": tm["waypoint_l1"],
        "train_penalty_red_light": tm.get("penalty_red_light"),
        "train_penalty_stop_sign": tm.get("penalty_stop_sign"),
        "train_penalty_speed": tm.get("penalty_speed"),
        **TurnL1.merged([p[2] for p in parts]).metrics("train"),
        "train_terms": tm,
    }


def _write_metrics(path: Path, history: list[dict]) -> None:
    """``metrics.jsonl``: one line per finished epoch."""
    text = "".join(json.dumps(r, sort_keys=True, allow_nan=False) + "\n" for r in history)
    atomic_write_bytes(path, text.encode())


def _save_state(
    path: Path, run: _Run, epoch: int, config: TrainConfig, split: dict, world_size: int
) -> None:
    """``training_state.pt``: everything a resume needs, in one self-contained file.

    A resume may use another number of DDP processes (``world_size`` is recorded only).
    """
    buf = io.BytesIO()
    torch.save(
        {
            "format_version": STATE_FORMAT_VERSION,
            "epoch": epoch,
            "model": {k: v.detach().cpu() for k, v in run.model.state_dict().items()},
            "optimizer": run.optimizer.state_dict(),
            "best_value": run.best_value,
            "best_epoch": run.best_epoch,
            # JSON text keeps the state loadable with weights_only=True.
            "history": json.dumps(run.history, allow_nan=False),
            "train_config": config.to_dict(),
            "split": split,
            "world_size": world_size,
        },
        buf,
    )
    atomic_write_bytes(path, buf.getvalue())


def _log_epoch(record: dict[str, Any], epochs: int) -> None:
    """Log the one-line summary of a finished epoch (the CLI prints it above the progress bars)."""
    val_txt = (
        f"val loss {record['val_loss']:.4f}, val L1 {record['val_waypoint_l1']:.3f} m"
        if record["val_loss"] is not None
        else "no validation"
    )
    log.info(
        f"epoch {record['epoch']}/{epochs}: train loss {record['train_loss']:.4f}, "
        f"{val_txt}, {record['train_samples_per_s'] or 0:.0f} samples/s"
        + (
            f", driving score {record['eval_driving_score']:.1f} %"
            if record["eval_driving_score"] is not None
            else ""
        )
        + (" (best)" if record["is_best"] else "")
    )
