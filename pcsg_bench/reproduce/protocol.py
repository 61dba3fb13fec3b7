"""A reproduction protocol: the one budget every model of Tables I–III is collected, trained and
evaluated with (:class:`Protocol`), and the named protocols of ``pcsg-bench reproduce``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["PROTOCOLS", "Protocol", "get_protocol"]


@dataclass(frozen=True)
class Protocol:
    """What every model of a reproduction shares.

    Attributes:
        name: The protocol's name (``cpu``, ``gpu``, ``smoke``).
        preset: Sensor and model preset: ``small`` or ``paper``.
        frames: Frames of the one training dataset, recorded by the expert on
            ``collect_suite`` with the extra labels (TransFuser+ and InterFuser need them) [-].
        collect_suite: The suite the dataset is recorded on: ``training-scenarios`` (the
            ``training`` routes with scenarios placed as on ``town05-long-like``, as
            TransFuser's training routes carry them).
        collect_seed: Seed of the collection [-].
        exclude_flagged: Train without the episodes whose expert committed an infraction or
            failed its route (``TrainConfig.exclude_flagged``): on ``training-scenarios`` the
            expert is blocked or times out on about 3 % of the routes, minutes of standing still
            that would teach every model to stand still.
        epochs: Training epochs of every model [-].
        batch_size: Frames per optimiser step (the global batch) [-].
        lr: AdamW learning rate [-].
        train_seed: Seed of every training run [-].
        device: Training device: ``cpu`` or ``cuda``.
        precision: Training forward arithmetic: ``fp32`` or ``bf16`` (``TrainConfig.precision``).
        threads: torch threads of a training run [-]; None: torch's default.
        eval_suite: The suite of the tables.
        eval_seeds: Evaluation seeds of every model on ``eval_suite`` [-].
        val_suite: The suite that chooses each model's checkpoint (``best/`` by validation
            loss, or ``last/``: the one with the higher driving score there).
        val_routes: The first this many routes of ``val_suite`` choose it (1 seed) [-].
        workers: Episodes driven at once by the collection and the evaluations [-].
        models: The models a reproduction without ``only`` trains (names of
            :data:`~pcsg_bench.reproduce.models.REPRO_MODELS`); None: all of Tables I–III.
        val_towns: Towns held out of training to choose ``best/`` by validation loss
            (``TrainConfig.val_towns``); None: the dataset's last town; ``()``: no validation.
        blocked_time: Agent-blocked timeout of every evaluation [s] (``EvalConfig.blocked_time``);
            None: the leaderboard's 180 s. Only ``smoke`` shortens it: its untrained models
            stand still, and each would stand 180 simulated seconds per route.
    """

    name: str
    preset: str = "small"
    frames: int = 30_000
    collect_suite: str = "training-scenarios"
    collect_seed: int = 0
    exclude_flagged: bool = True
    epochs: int = 10
    batch_size: int = 32
    lr: float = 1e-4
    train_seed: int = 0
    device: str = "cpu"
    precision: str = "fp32"
    threads: int | None = None
    eval_suite: str = "town05-long-like"
    eval_seeds: int = 3
    val_suite: str = "town05-short-like"
    val_routes: int = 8
    workers: int = 2
    models: tuple[str, ...] | None = None
    val_towns: tuple[str, ...] | None = None
    blocked_time: float | None = None

    def __post_init__(self) -> None:
        if self.models is not None:
            from pcsg_bench.reproduce.models import select_models

            select_models(self.models)  # raises with the known names
            object.__setattr__(self, "models", tuple(self.models))
        if self.val_towns is not None:
            object.__setattr__(self, "val_towns", tuple(self.val_towns))
        if self.blocked_time is not None and not self.blocked_time > 0:
            raise ValueError(f"Protocol.blocked_time must be > 0 [s], got {self.blocked_time!r}")

    def to_dict(self) -> dict[str, Any]:
        """The protocol as JSON (recorded in the reproduction folder)."""
        d = asdict(self)
        for key in ("models", "val_towns"):
            if d[key] is not None:
                d[key] = list(d[key])  # as JSON reads it back
        return d


#: The named protocols. ``cpu`` is sized for about 8 hours on the 2-core reference machine from
#: the speeds measured (``docs/reproduce.md``): bf16 training at batch 64 runs P-CSG ``small`` at
#: 240–307 samples/s on the real dataset (TransFuser+ and InterFuser slower), so the 14 models ×
#: 8 epochs of ~24 K training frames take ≈ 3.5 h; a ``small`` model evaluates
#: ``town05-long-like`` in ≤ 5 min per seed with 2 workers: 14 × (3 seeds + validation) ≈ 4 h;
#: the collection 6.5 min. ``gpu`` trains the ``paper`` presets on a GPU (collection and
#: evaluation on its CPU cores); ``smoke`` runs the whole pipeline on the ``smoke`` routes in
#: under 2 minutes on 2 cores (a check of the pipeline, not a result): one P-CSG and one
#: baseline, fp32 (emulated bf16 is 10× slower on CPUs without it), a 20 s blocked timeout.
PROTOCOLS = {
    "cpu": Protocol("cpu", frames=32_000, epochs=8, batch_size=64, precision="bf16"),
    "gpu": Protocol("gpu", preset="paper", device="cuda", precision="bf16", workers=8),
    "smoke": Protocol(
        "smoke",
        frames=200,
        collect_suite="smoke",
        epochs=1,
        eval_suite="smoke",
        eval_seeds=1,
        precision="fp32",
        val_suite="smoke",
        val_routes=1,
        models=("pcsg", "late_fusion"),
        val_towns=(),  # the smoke routes are all of one town
        blocked_time=20.0,
    ),
}


def get_protocol(name: str) -> Protocol:
    """The protocol named ``name``.

    Raises:
        ValueError: Not a protocol (the names listed).
    """
    try:
        return PROTOCOLS[name]
    except KeyError:
        raise ValueError(f"unknown protocol {name!r}; the protocols: {sorted(PROTOCOLS)}") from None
