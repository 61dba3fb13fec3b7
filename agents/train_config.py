"""The configuration of a training run (:class:`TrainConfig`) and the model config it builds.

:func:`build_model_config` turns a run's model kind, preset and ablation switches into the
model's config (``PCSGConfig`` / ``LateFusionConfig``), which the checkpoints store.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from pcsg_bench.agents.config_dict import DictConfig
from pcsg_bench.agents.model_config import MODEL_PRESETS, ModelConfig
from pcsg_bench.agents.model_kinds import MODEL_KINDS, get_model_kind
from pcsg_bench.core.bounds import MAX_EPOCHS, check_at_most

__all__ = [
    "AGENT_KINDS",
    "BEST_METRICS",
    "DEVICES",
    "MODEL_PRESETS",
    "PRECISIONS",
    "TrainConfig",
    "build_model_config",
]

#: The model kinds a run can train (``TrainConfig.agent``).
AGENT_KINDS = tuple(MODEL_KINDS)
#: Quantities that can select the best checkpoint: the validation "loss" and "waypoint_l1" (lower
#: is better), or the closed-loop "driving_score" of ``eval_every`` (higher is better).
BEST_METRICS = ("loss", "waypoint_l1", "driving_score")
#: The penalty weights a run may override (``TrainConfig.lambda_*``).
LAMBDAS = ("lambda_red", "lambda_speed", "lambda_stop")
#: Devices a run can train on (``TrainConfig.device``).
DEVICES = ("cpu", "cuda")
#: Arithmetic of the forward pass (``TrainConfig.precision``): float32, bfloat16 autocast, or
#: "auto" = bf16 where the device computes it natively (:mod:`pcsg_bench.agents.precision`).
PRECISIONS = ("fp32", "bf16", "auto")
#: Ablation switches of a run, applied in this order to the model preset.
ABLATION_SWITCHES = ("no_csg", "no_penalty")


@dataclass(frozen=True)
class TrainConfig(DictConfig):
    """Everything that defines a training run (the ``pcsg-bench train`` options).

    Attributes:
        data: Dataset directory (written by ``pcsg-bench collect`` / ``DatasetWriter``).
        out: Run directory receiving checkpoints, metrics and plots.
        agent: Model kind (``pcsg_bench.agents.model_kinds``): "pcsg", "late_fusion", "transfuser",
            "geometric_fusion", "transfuser_plus" or "interfuser".
        preset: Model preset "small" or "paper"; the dataset must use the same sensor preset.
        epochs: Total epochs of the run [-] (on resume: train until this many are done).
        batch_size: Frames per optimiser step, over all DDP processes (the effective batch;
            each of N processes takes batch_size / N) [-]; release 32.
        lr: AdamW learning rate [-]; release 1e-4.
        weight_decay: AdamW decoupled weight decay [-] (torch default 0.01).
        no_csg: P-CSG "No CSG" ablation: no cross-generation decoders, no alignment [bool].
        no_penalty: All penalty weights λ = 0 (pure imitation) [bool].
        lambda_red: λ1 red-light penalty weight [1/m]; None = the model preset's (P-CSG 0.5).
        lambda_speed: λ2 speed penalty weight [s/m]; None = preset (P-CSG 0.01).
        lambda_stop: λ3 stop-sign penalty weight [s/m]; None = preset (P-CSG 0.5).
        val_towns: Towns whose episodes form the validation set; None = the last dataset town
            in alphabetical order (needs >= 2 towns); () = no validation (the best checkpoint
            is then chosen on the training loss).
        best_metric: Which quantity selects ``best/``: the validation "loss" (total loss) or
            "waypoint_l1" [m], lower is better; or "driving_score" [%], the closed-loop score of
            ``eval_every``, higher is better (it needs ``eval_every`` > 0).
        exclude_flagged: Leave out episodes whose expert committed an infraction (on-policy
            episodes, driven by a learner, stay: their labels are the expert's) [bool].
        turn_threshold: A frame whose label waypoint at +2 s lies more than this sideways is a
            turning frame (:mod:`pcsg_bench.agents.turn_frames`) [m].
        turn_weight: Weight of a turning frame in the waypoint L1 (the others weigh 1; the loss
            is the weighted mean) [-]; 1 = TransFuser's plain mean. Turns are ≈ 10 % of the
            expert's frames and a plain mean under-predicts them (``docs/agents.md`` §Turns).
        start_weight: Weight of a moving-off frame in the waypoint L1 — the ego stands and its
            label makes the controller go (:func:`pcsg_bench.agents.turn_frames.moving_off`) —
            multiplied with ``turn_weight`` on a frame that is both [-]; 1 = no extra weight.
            A third of the expert's standing frames move off, so a standing learner is pulled
            to stand (``docs/agents.md`` §Moving off).
        measurements: What the model reads of the measurements vector: P-CSG "speed",
            "paper" or "none", the privileged student "speed" or "none" (the other agents have
            no such choice); None = the model's default ("speed").
            "none" removes the speed input, the path of the inertia problem
            (``docs/agents.md`` §Measurements).
        brake_head: Add P-CSG's learned brake for road users (``PCSGConfig.brake_head``,
            :mod:`pcsg_bench.agents.brake_head`; not in the paper). With ``init``, a checkpoint
            without the head may start the run: its weights load and the head starts fresh.
        model_overrides: Extra model config fields (e.g. ``{"waypoint_l1": "sum"}``), applied
            after the preset and ablations; validated by the model config.
        eval_every: Drive the epoch's model on ``eval_suite`` every this many epochs (and after
            the last) and log its driving score, route completion and infraction penalty
            (``eval_*`` in ``metrics.jsonl``; ``RUN/eval/epoch-NNNN/results.json`` in the
            leaderboard layout) [epochs]; 0 = never (:mod:`pcsg_bench.agents.closed_loop_eval`).
        eval_suite: Route suite of those evaluations (evaluation seed 0, as ``pcsg-bench
            evaluate --seeds 1`` drives it).
        eval_routes: The first this many routes of ``eval_suite`` [-]; 0 = all of them.
        eval_workers: Route runs driven at once during an evaluation [-] (processes; training
            waits for them).
        init: Checkpoint directory whose weights start the run (a warm start: a DAgger
            iteration from the previous model); it must be of the same agent, preset and model
            options. None = initialised from ``seed``. The optimiser starts fresh.
        seed: Seed of the initialisation, shuffling and any stochastic layer [-].
        num_workers: DataLoader worker processes [-]; 0 loads in the training process (fastest
            on the 2-core reference machine: workers compete with the two compute threads).
        shuffle_pool: Episodes whose frames are shuffled together (see
            :class:`EpisodePoolSampler`); also the size of the decoded-episode cache [-].
        threads: torch intra-op threads during the run, per process [-]; None = leave torch's
            setting (under ddp: the CPU cores divided among the processes).
        device: Where the model trains: "cpu" or "cuda" (under DDP each process uses
            ``cuda:LOCAL_RANK``).
        ddp: DDP processes to start on this machine [-]; 1 = this process only (or, when
            started by torchrun, the processes torchrun started). The gradients, the batch-norm
            statistics and the metrics are those of one process on the same batch.
        precision: Arithmetic of the training and validation forward passes: "fp32", or
            "bf16" = bfloat16 autocast of the convolutions and matrix products (weights, the
            optimiser and the loss stay float32). bf16 is about 1.3× faster on a CPU with native
            bfloat16 (AMX / AVX-512 BF16) and on recent GPUs, and about 10× slower where it is
            emulated (an AVX2-only CPU); "auto" picks bf16 only where it is native (the run
            records the choice). The checkpoint is float32 and the agent drives in float32.
        sync_batch_norm: Under DDP, normalise batch norms with the statistics of the global
            batch (exactly one process's maths; on the CPU it costs two small all-reduces per
            layer and step) [bool]; off = each process's own share (faster, the TransFuser
            convention, no longer equal to one process).
        progress: Show tqdm progress bars and a per-epoch summary on stderr [bool].
        resume: Continue the run in ``out`` from its last finished epoch [bool].
    """

    data: str
    out: str
    agent: str = "pcsg"
    preset: str = "small"
    epochs: int = 10
    batch_size: int = 32
    lr: float = 1e-4
    weight_decay: float = 0.01
    no_csg: bool = False
    no_penalty: bool = False
    lambda_red: float | None = None
    lambda_speed: float | None = None
    lambda_stop: float | None = None
    val_towns: tuple[str, ...] | None = None
    best_metric: str = "loss"
    exclude_flagged: bool = False
    turn_threshold: float = 1.5
    turn_weight: float = 3.0
    start_weight: float = 1.0
    measurements: str | None = None
    brake_head: bool = False
    model_overrides: dict[str, Any] = field(default_factory=dict)
    eval_every: int = 0
    eval_suite: str = "smoke"
    eval_routes: int = 0
    eval_workers: int = 1
    init: str | None = None
    seed: int = 0
    num_workers: int = 0
    shuffle_pool: int = 8
    threads: int | None = None
    device: str = "cpu"
    ddp: int = 1
    precision: str = "fp32"
    sync_batch_norm: bool = True
    progress: bool = True
    resume: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", os.fspath(self.data))
        object.__setattr__(self, "out", os.fspath(self.out))
        if not self.data:
            raise ValueError("TrainConfig.data must name the dataset directory")
        if not self.out:
            raise ValueError("TrainConfig.out must name the run directory")
        if self.agent not in MODEL_KINDS:  # read now: kinds registered later count too
            raise ValueError(
                f"TrainConfig.agent must be one of {tuple(MODEL_KINDS)}, got {self.agent!r}"
            )
        if self.preset not in MODEL_PRESETS:
            raise ValueError(
                f"TrainConfig.preset must be one of {MODEL_PRESETS}, got {self.preset!r}"
            )
        for name in ("epochs", "batch_size", "shuffle_pool", "ddp", "eval_workers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"TrainConfig.{name} must be an integer >= 1, got {v!r}")
        check_at_most("TrainConfig.epochs", self.epochs, MAX_EPOCHS)
        for name in ("seed", "num_workers", "eval_every", "eval_routes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"TrainConfig.{name} must be an integer >= 0, got {v!r}")
        if self.threads is not None and (
            isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads < 1
        ):
            raise ValueError(f"TrainConfig.threads must be None or >= 1, got {self.threads!r}")
        if self.batch_size % self.ddp:
            raise ValueError(
                f"TrainConfig.batch_size {self.batch_size} (the batch over all processes) must be "
                f"divisible by ddp = {self.ddp} processes"
            )
        if self.device not in DEVICES:
            raise ValueError(f"TrainConfig.device must be one of {DEVICES}, got {self.device!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(
                f"TrainConfig.precision must be one of {PRECISIONS}, got {self.precision!r}"
            )
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"TrainConfig.lr must be finite and > 0, got {self.lr}")
        if self.init is not None:
            object.__setattr__(self, "init", os.fspath(self.init))
            if not os.path.isfile(os.path.join(self.init, "config.json")):
                raise ValueError(f"TrainConfig.init: no checkpoint at {self.init}")
        if not (math.isfinite(self.turn_threshold) and self.turn_threshold > 0):
            raise ValueError(f"TrainConfig.turn_threshold must be > 0 m, got {self.turn_threshold}")
        if not (math.isfinite(self.turn_weight) and self.turn_weight > 0):
            raise ValueError(
                f"TrainConfig.turn_weight must be finite and > 0, got {self.turn_weight}"
            )
        if not (math.isfinite(self.start_weight) and self.start_weight > 0):
            raise ValueError(
                f"TrainConfig.start_weight must be finite and > 0, got {self.start_weight}"
            )
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"TrainConfig.weight_decay must be >= 0, got {self.weight_decay}")
        for name in LAMBDAS:
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ValueError(f"TrainConfig.{name} must be finite and >= 0, got {v}")
            if self.no_penalty and v is not None and v > 0:
                raise ValueError(
                    f"no_penalty sets every λ to 0 but {name} = {v} was given; use one or the other"
                )
        if self.no_csg and not MODEL_KINDS[self.agent].has_csg:
            raise ValueError(
                f"no_csg is a P-CSG ablation; {MODEL_KINDS[self.agent].title} has no CSG to "
                "switch off"
            )
        if self.val_towns is not None:
            if isinstance(self.val_towns, str):
                raise ValueError(
                    f"TrainConfig.val_towns must be a list of town names, got the string "
                    f"{self.val_towns!r}"
                )
            object.__setattr__(self, "val_towns", tuple(str(t) for t in self.val_towns))
            if len(set(self.val_towns)) != len(self.val_towns):
                raise ValueError(f"TrainConfig.val_towns has duplicates: {self.val_towns}")
        if self.best_metric not in BEST_METRICS:
            raise ValueError(
                f"TrainConfig.best_metric must be one of {BEST_METRICS}, got {self.best_metric!r}"
            )
        self._check_eval()
        if not isinstance(self.model_overrides, Mapping):
            raise ValueError("TrainConfig.model_overrides must be a dict of model config fields")
        object.__setattr__(self, "model_overrides", dict(self.model_overrides))
        try:
            json.dumps(self.model_overrides, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"TrainConfig.model_overrides must be JSON-serialisable: {e}") from e
        if self.measurements is not None or self.brake_head:
            build_model_config(self)  # the agent has the option and the value is one of its choices

    def _check_eval(self) -> None:
        """The closed-loop evaluation fields: a known suite with enough routes."""
        from pcsg_bench.envs.suites import get_suite

        if self.best_metric == "driving_score" and not self.eval_every:
            raise ValueError(
                "TrainConfig.best_metric 'driving_score' needs closed-loop evaluations: set "
                "eval_every (e.g. 1)"
            )
        if not self.eval_every:
            return
        n = len(get_suite(self.eval_suite).routes)  # raises naming the valid suites
        if self.eval_routes > n:
            raise ValueError(
                f"TrainConfig.eval_routes = {self.eval_routes}, but suite {self.eval_suite!r} "
                f"has {n} routes"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict of every field (``val_towns`` as a list, as JSON reads it)."""
        d = super().to_dict()
        if d["val_towns"] is not None:
            d["val_towns"] = list(d["val_towns"])
        return d


def build_model_config(config: TrainConfig) -> ModelConfig:
    """The model config of a run: preset, then ablations, then λ, then ``model_overrides``.

    Raises:
        ValueError: If an override names an unknown field or gives an invalid value.
    """
    mc = get_model_kind(config.agent).config_cls.preset(config.preset)
    for name in ABLATION_SWITCHES:
        if getattr(config, name):
            mc = mc.ablation(name)
    lambdas = {k: getattr(config, k) for k in LAMBDAS if getattr(config, k) is not None}
    if config.measurements is not None:
        if "measurements" not in {f.name for f in fields(mc)}:
            raise ValueError(
                f"TrainConfig.measurements: the {config.agent} agent has no measurements "
                "option (only pcsg and privileged have one)"
            )
        lambdas["measurements"] = config.measurements
    if config.brake_head:
        if "brake_head" not in {f.name for f in fields(mc)}:
            raise ValueError(
                f"TrainConfig.brake_head: the {config.agent} agent has no brake head (only pcsg)"
            )
        lambdas["brake_head"] = True
    overrides = {**lambdas, **config.model_overrides}
    if overrides:
        known = {f.name for f in fields(mc)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(
                f"unknown {type(mc).__name__} field(s) {unknown} in model_overrides; "
                f"valid: {sorted(known)}"
            )
        mc = type(mc).from_dict({**mc.to_dict(), **overrides})
    return mc
