"""DAgger with the exact expert (``pcsg-bench dagger``): on-policy relabelling, iterated.

Each iteration k = 1 … N, in ``out/iter-k/``:

1. ``data/``: the current model (``init`` for k = 1, then iteration k − 1's ``run/best``) drives
   the training suite, β-mixed with the expert (β_k = ``beta`` · ``beta_decay``^(k−1)), and the
   expert labels every recorded state from that state (``collect --policy``,
   :mod:`pcsg_bench.expert.on_policy`); with ``critical_only`` only the states where the two
   disagree are kept (DA-RB). The collection seed is ``seed + k``, so episode ids never collide.
2. ``merged/``: the expert's dataset and every iteration's on-policy data so far, by hard links
   (:func:`~pcsg_bench.dataset.merge.merge_datasets`) — DAgger's aggregated dataset.
3. ``run/``: the model trained on it for ``epochs``, warm-started from the current model
   (``train --init``).

Every step resumes at its own grain (a collection per episode, training per epoch, a finished
merge is kept), so a killed run continues where it stopped with ``resume``. ``dagger.json`` in
``out`` records the configuration and, per finished iteration, its frames and best checkpoint.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from pcsg_bench.core.atomic import atomic_write_bytes
from pcsg_bench.core.bounds import (
    MAX_DAGGER_ITERATIONS,
    MAX_EPISODES,
    MAX_EPOCHS,
    MAX_FRAMES,
    check_at_most,
)
from pcsg_bench.core.resume_note import note_nothing_to_resume
from pcsg_bench.envs.suites import get_suite

__all__ = ["DEFAULT_FRAMES", "DaggerConfig", "dagger"]

STATE_FILE = "dagger.json"
DEFAULT_FRAMES = 10_000  # on-policy frames per iteration when neither frames nor episodes is set
#: TrainConfig fields an iteration takes over from the run that trained ``init``, with their
#: types: the waypoint-loss frame weights, and the training seed (a second training seed of a
#: recipe is then a second ``train --seed`` for rung 1, and DAgger follows it).
INHERITED_TRAIN_FIELDS: dict[str, type] = {
    "turn_threshold": float,
    "turn_weight": float,
    "start_weight": float,
    "seed": int,
}


@dataclass(frozen=True)
class DaggerConfig:
    """A DAgger run.

    Attributes:
        data: The expert's dataset (``pcsg-bench collect``).
        init: The model trained on it (a checkpoint directory): iteration 1's driver.
        out: The run's folder.
        iterations: DAgger iterations N [-].
        suite: The suite the learner drives.
        frames: On-policy frames recorded per iteration (exclusive with ``episodes``; neither
            given: :data:`DEFAULT_FRAMES`) [-].
        episodes: On-policy episodes per iteration (exclusive with ``frames``) [-].
        beta: β of iteration 1: probability per step that the expert's control is executed [-].
        beta_decay: β is multiplied by this from one iteration to the next [-].
        critical_only: Keep only the critical states (DA-RB) [bool].
        epochs: Training epochs per iteration [-].
        batch_size: Training batch [-].
        lr: Training learning rate [-].
        val_towns: Validation towns of the training runs (``TrainConfig.val_towns``; None =
            the last town alphabetically, () = none).
        exclude_flagged: Train without the expert's episodes that have infractions
            (``TrainConfig.exclude_flagged``; on-policy episodes always stay) [bool].
        precision: Training arithmetic ("fp32", "bf16", "auto").
        workers: Episodes recorded at once [-].
        seed: Iteration k records with seed ``seed + k`` [-].
        resume: Continue the run in ``out`` [bool].
        progress: Progress bars [bool].
    """

    data: str
    init: str
    out: str
    iterations: int = 2
    suite: str = "training-scenarios"
    frames: int | None = None
    episodes: int | None = None
    beta: float = 0.5
    beta_decay: float = 0.5
    critical_only: bool = False
    epochs: int = 3
    batch_size: int = 32
    lr: float = 1e-4
    val_towns: tuple[str, ...] | None = None
    exclude_flagged: bool = True
    precision: str = "auto"
    workers: int | None = None
    seed: int = 1000
    resume: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        for name in ("data", "init", "out"):
            object.__setattr__(self, name, os.fspath(getattr(self, name)))
        if self.iterations < 1 or self.epochs < 1:
            raise ValueError("DaggerConfig.iterations and epochs must be >= 1")
        check_at_most("DaggerConfig.iterations", self.iterations, MAX_DAGGER_ITERATIONS)
        check_at_most("DaggerConfig.epochs", self.epochs, MAX_EPOCHS)
        check_at_most("DaggerConfig.frames", self.frames or 0, MAX_FRAMES)
        check_at_most("DaggerConfig.episodes", self.episodes or 0, MAX_EPISODES)
        if self.frames is not None and self.episodes is not None:
            raise ValueError("DaggerConfig: give frames or episodes, not both")
        if self.frames is None and self.episodes is None:
            object.__setattr__(self, "frames", DEFAULT_FRAMES)
        if self.val_towns is not None:
            object.__setattr__(self, "val_towns", tuple(self.val_towns))
        if not (0.0 <= self.beta <= 1.0 and 0.0 <= self.beta_decay <= 1.0):
            raise ValueError("DaggerConfig.beta and beta_decay must be in [0, 1]")
        get_suite(self.suite)  # raises with the valid names
        # The files last: a mistyped number is named even when the paths are wrong too.
        if not Path(self.data, "info.json").is_file():
            raise ValueError(f"DaggerConfig.data: no finalized dataset at {self.data}")
        if not Path(self.init, "config.json").is_file():
            raise ValueError(f"DaggerConfig.init: no checkpoint at {self.init}")

    @property
    def model(self) -> tuple[str, str, dict[str, Any]]:
        """``init``'s model kind, preset and the config fields that differ from the preset's:
        every iteration trains (and drives) exactly ``init``'s model."""
        from pcsg_bench.agents.checkpoint import read_checkpoint_config

        kind, config, _meta = read_checkpoint_config(self.init)
        preset = config.sensor_preset
        base = type(config).preset(preset).to_dict()
        overrides = {k: v for k, v in config.to_dict().items() if base[k] != v}
        return kind, preset, overrides

    @property
    def inherited_training(self) -> dict[str, float | int]:
        """The :data:`INHERITED_TRAIN_FIELDS` of the run that trained ``init`` (its
        ``train_config.json`` beside the checkpoint), so every iteration trains as it did;
        TrainConfig's defaults for a checkpoint without one (e.g. a shipped model)."""
        import json

        from pcsg_bench.agents.training import TRAIN_CONFIG_FILE

        path = Path(self.init).parent / TRAIN_CONFIG_FILE
        recorded = json.loads(path.read_text()).get("train", {}) if path.is_file() else {}
        return {k: kind(recorded[k]) for k, kind in INHERITED_TRAIN_FIELDS.items() if k in recorded}

    def beta_of(self, k: int) -> float:
        """β of iteration ``k`` (1-based)."""
        return self.beta * self.beta_decay ** (k - 1)

    def collect_config(self, k: int, policy: str):
        """Iteration ``k``'s on-policy collection."""
        from pcsg_bench.expert.recorder import CollectConfig

        kind, preset, _overrides = self.model
        return CollectConfig(
            out=str(Path(self.out, f"iter-{k}", "data")),
            suite=self.suite,
            frames=self.frames,
            episodes=self.episodes,
            sensors=preset,
            workers=self.workers,
            seed=self.seed + k,
            resume=True,
            policy=policy,
            policy_agent=kind,
            beta=self.beta_of(k),
            critical_only=self.critical_only,
        )

    def train_config(self, k: int, data: str, init: str):
        """Iteration ``k``'s training run on the aggregated data, warm-started from ``init``, with
        the frame weights and seed of the run that trained it (:attr:`inherited_training`)."""
        from pcsg_bench.agents.train_config import TrainConfig

        run = Path(self.out, f"iter-{k}", "run")
        kind, preset, overrides = self.model
        return TrainConfig(
            data=data,
            out=str(run),
            agent=kind,
            preset=preset,
            model_overrides=overrides,
            epochs=self.epochs,
            batch_size=self.batch_size,
            lr=self.lr,
            val_towns=self.val_towns,
            exclude_flagged=self.exclude_flagged,
            precision=self.precision,
            init=init,
            progress=self.progress,
            **self.inherited_training,
            resume=(run / "training_state.pt").is_file(),
        )


def dagger(config: DaggerConfig) -> Path:
    """Run (or resume) the iterations; returns the last iteration's best checkpoint.

    Raises:
        FileExistsError: ``out`` holds another run and ``resume`` is False.
        ValueError: ``resume`` with a configuration other than the stored one.
    """
    from pcsg_bench.agents.training import train
    from pcsg_bench.dataset.merge import merge_datasets
    from pcsg_bench.expert.recorder import collect

    out = Path(config.out)
    state = _open_state(config, out)
    policy = config.init
    on_policy: list[str] = []
    for k in range(1, config.iterations + 1):
        info = collect(config.collect_config(k, policy), progress=config.progress)
        on_policy.append(str(out / f"iter-{k}" / "data"))
        merged = out / f"iter-{k}" / "merged"
        if not (merged / "info.json").is_file():
            _remove_partial(merged)
            merge_datasets([config.data, *on_policy], merged)
        best = train(config.train_config(k, str(merged), policy))
        state["iterations"][str(k)] = {
            "beta": config.beta_of(k),
            "policy": policy,
            "on_policy_frames": info["totals"]["frames"],
            "best": str(best),
        }
        atomic_write_bytes(out / STATE_FILE, _json(state))
        policy = str(best)
    return Path(policy)


def _open_state(config: DaggerConfig, out: Path) -> dict[str, Any]:
    """``dagger.json``: a new run's, or a resumed run's after checking its configuration."""
    stored = out / STATE_FILE
    volatile = ("resume", "progress", "workers")
    # As stored (JSON: tuples become lists), so that a resume compares like with like.
    settings = json.loads(
        json.dumps({k: v for k, v in asdict(config).items() if k not in volatile})
    )
    if stored.is_file():
        if not config.resume:
            raise FileExistsError(f"{out} holds a DAgger run: pass --resume or choose --out")
        state = json.loads(stored.read_text())
        old = {k: v for k, v in state["config"].items() if k != "iterations"}
        new = {k: v for k, v in settings.items() if k != "iterations"}
        if old != new:
            diff = sorted(k for k in new if old.get(k) != new[k])
            raise ValueError(f"{out} was run with other settings ({diff}); choose another --out")
        state["config"] = settings
        return state
    if out.exists() and any(out.iterdir()) and not config.resume:
        raise FileExistsError(f"{out} is not empty: choose a new folder for the DAgger run")
    if config.resume:
        note_nothing_to_resume(out, "DAgger run", f"no {STATE_FILE}")
    out.mkdir(parents=True, exist_ok=True)
    state = {"config": settings, "iterations": {}}
    atomic_write_bytes(stored, _json(state))
    return state


def _remove_partial(merged: Path) -> None:
    """A merge that was killed before its index: its links are removed and the merge redone."""
    import shutil

    if merged.exists():
        shutil.rmtree(merged)


def _json(doc: dict) -> bytes:
    return (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode()
