"""The reproduction driver behind ``pcsg-bench reproduce``: collect, train, choose, evaluate,
tabulate, each step through the library function of its command.

Folder ``out``::

    reproduce.json            the protocol (a resume with another one is refused)
    data/                     the one training dataset (``collect``)
    models/NAME/train/        the model's training run (``train``: metrics.jsonl, best/, last/)
    models/NAME/val-best/     best/ and last/ on the validation routes (``evaluate``, 1 seed)
    models/NAME/val-last/
    models/NAME/choice.json   the chosen checkpoint and the driving scores that chose it
    models/NAME/eval/         the chosen checkpoint on the tables' suite (``evaluate``)
    models/NAME/efficiency.json  parameters, training frames and time, inference time
    tables.md, tables.json    Tables I–III beside the paper's numbers (:mod:`.tables`)

Every step resumes at its own grain, as its command does (the collection by episode, a training
run by epoch, an evaluation by route × seed), and a finished step is not redone, so an
interrupted reproduction rerun with ``resume`` continues where it stopped and ends with the same
files. Each model's folder is complete on its own once its ``eval/results.json`` is finished.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.reproduce.models import ReproModel, select_models
from pcsg_bench.reproduce.protocol import Protocol

__all__ = ["ModelFolder", "reproduce"]

log = logging.getLogger(__name__)

PROTOCOL_FILE = "reproduce.json"
CHOICE_FILE = "choice.json"
EFFICIENCY_FILE = "efficiency.json"


@dataclass(frozen=True)
class ModelFolder:
    """Where one model's steps write (``out/models/NAME``)."""

    root: Path

    @property
    def train(self) -> Path:
        return self.root / "train"

    def val(self, which: str) -> Path:
        """The validation evaluation of checkpoint ``which`` (``best`` or ``last``)."""
        return self.root / f"val-{which}"

    @property
    def eval(self) -> Path:
        return self.root / "eval"

    @property
    def choice(self) -> Path:
        return self.root / CHOICE_FILE

    @property
    def efficiency(self) -> Path:
        return self.root / EFFICIENCY_FILE


def reproduce(
    protocol: Protocol,
    out: str | Path,
    *,
    only: tuple[str, ...] | None = None,
    resume: bool = False,
    progress: bool = True,
    export: str | Path | None = None,
) -> Path:
    """Run (or resume) a reproduction; returns the path of ``tables.md``.

    Args:
        protocol: The shared budget.
        out: The reproduction folder.
        only: Only these models (:data:`~pcsg_bench.reproduce.models.REPRO_MODELS` names);
            None: the protocol's ``models``. The tables hold every model whose evaluation is
            finished.
        resume: Continue the reproduction in ``out``. A model whose ``efficiency.json`` (its
            last step) is there is finished and not touched, even without its checkpoints
            (e.g. its evidence copied back from a commit).
        progress: Progress bars.
        export: Also copy the evidence (:func:`~pcsg_bench.reproduce.evidence.export_evidence`)
            here after each finished model and at the end, so each can be committed alone.

    Raises:
        FileExistsError: ``out`` holds a reproduction and ``resume`` is False.
        ValueError: ``out`` holds a reproduction of another protocol, or an unknown model.
    """
    from pcsg_bench.reproduce.evidence import export_evidence
    from pcsg_bench.reproduce.tables import write_tables

    models = select_models(only or protocol.models)
    out = Path(out)
    _claim_folder(out, protocol, resume)
    data = collect_dataset(protocol, out / "data", progress)
    for model in models:
        folder = ModelFolder(out / "models" / model.name)
        if folder.efficiency.is_file():
            log.info(f"{model.name}: finished")
            continue
        log.info(f"{model.name}: training")
        train_model(protocol, model, data, folder, progress)
        log.info(f"{model.name}: choosing the checkpoint on {protocol.val_suite}")
        chosen = choose_checkpoint(protocol, model, folder, progress)
        log.info(f"{model.name}: evaluating {chosen.name}/ on {protocol.eval_suite}")
        evaluate_model(protocol, model, chosen, folder, progress)
        measure_efficiency(model, chosen, folder)
        if export is not None:
            write_tables(protocol, out)
            export_evidence(out, export)
    tables = write_tables(protocol, out)
    if export is not None:
        export_evidence(out, export)
    return tables


def _claim_folder(out: Path, protocol: Protocol, resume: bool) -> None:
    """Record the protocol in ``out``, or check it against the recorded one on resume."""
    path = out / PROTOCOL_FILE
    if path.exists():
        if not resume:
            raise FileExistsError(
                f"{out} holds a reproduction: pass --resume to continue it, or choose --out"
            )
        recorded, wanted = json.loads(path.read_text(encoding="utf-8")), protocol.to_dict()
        if recorded != wanted:
            diff = sorted(
                k for k in recorded.keys() | wanted.keys() if recorded.get(k) != wanted.get(k)
            )
            raise ValueError(
                f"{out} holds a reproduction of another protocol (differs in {diff}); resume "
                "it with the same protocol, or choose --out"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, protocol.to_dict())


def collect_dataset(protocol: Protocol, out: Path, progress: bool) -> Path:
    """The training dataset (recorded, or completed when a collection was interrupted)."""
    from pcsg_bench.expert.recorder import CollectConfig, collect

    config = CollectConfig(
        out=str(out),
        suite=protocol.collect_suite,
        frames=protocol.frames,
        sensors=protocol.preset,
        seed=protocol.collect_seed,
        workers=protocol.workers,
        extra_labels=True,
        resume=out.exists(),  # an interrupted collection continues
    )
    collect(config, progress=progress)
    return out


def train_model(
    protocol: Protocol, model: ReproModel, data: Path, folder: ModelFolder, progress: bool
) -> None:
    """Train (or finish training) one model with the protocol's budget."""
    from pcsg_bench.agents.training import TRAIN_CONFIG_FILE, TrainConfig, train

    config = TrainConfig(
        data=str(data),
        out=str(folder.train),
        agent=model.agent,
        preset=protocol.preset,
        epochs=protocol.epochs,
        batch_size=protocol.batch_size,
        lr=protocol.lr,
        seed=protocol.train_seed,
        exclude_flagged=protocol.exclude_flagged,
        val_towns=protocol.val_towns,
        device=protocol.device,
        precision=protocol.precision,
        threads=protocol.threads,
        progress=progress,
        resume=(folder.train / TRAIN_CONFIG_FILE).is_file(),
        **model.switches,
    )
    train(config)


def _validation_routes(protocol: Protocol) -> tuple[str, ...]:
    from pcsg_bench.envs.suites import get_suite

    return tuple(get_suite(protocol.val_suite).route_ids[: protocol.val_routes])


def choose_checkpoint(
    protocol: Protocol, model: ReproModel, folder: ModelFolder, progress: bool
) -> Path:
    """``best/`` or ``last/``: the one with the higher driving score on the validation routes.

    ``best/`` is the epoch of the lowest validation loss. When it is the last epoch the two are
    the same weights and one evaluation decides nothing: ``best/`` is taken. Ties go to
    ``best/``. The scores are recorded in ``choice.json``.
    """
    from pcsg_bench.core.content_hash import content_hash

    best, last = folder.train / "best", folder.train / "last"
    candidates = [best] if content_hash(best) == content_hash(last) else [best, last]
    routes = _validation_routes(protocol)
    scores = {
        c.name: _validation_score(protocol, model, c, routes, folder, progress) for c in candidates
    }
    chosen = max(candidates, key=lambda c: (scores[c.name], c.name == "best"))
    write_json_atomic(
        folder.choice,
        {
            "chosen": chosen.name,
            "driving_score": scores,
            "suite": protocol.val_suite,
            "routes": list(routes),
        },
    )
    return chosen


def _validation_score(
    protocol: Protocol,
    model: ReproModel,
    checkpoint: Path,
    routes: tuple[str, ...],
    folder: ModelFolder,
    progress: bool,
) -> float:
    from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate

    config = EvalConfig(
        routes=protocol.val_suite,
        route_ids=routes,
        agent=model.agent,
        checkpoint=str(checkpoint),
        out=str(folder.val(checkpoint.name)),
        seeds=1,
        workers=protocol.workers,
        resume=folder.val(checkpoint.name).exists(),  # an interrupted evaluation continues
        blocked_time=protocol.blocked_time,
        label=f"{model.name}@{checkpoint.name}",
    )
    return _driving_score(evaluate(config, progress=progress))


def _driving_score(results: Path) -> float:
    from pcsg_bench.leaderboard.report import leaderboard_table
    from pcsg_bench.leaderboard.results import load_results

    return float(leaderboard_table([load_results(results)])[0].metrics["driving_score"].mean)


def evaluate_model(
    protocol: Protocol, model: ReproModel, checkpoint: Path, folder: ModelFolder, progress: bool
) -> Path:
    """The chosen checkpoint on the tables' suite with the protocol's seeds."""
    from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate

    config = EvalConfig(
        routes=protocol.eval_suite,
        agent=model.agent,
        checkpoint=str(checkpoint),
        out=str(folder.eval),
        seeds=protocol.eval_seeds,
        workers=protocol.workers,
        resume=folder.eval.exists(),
        blocked_time=protocol.blocked_time,
        label=model.name,
    )
    return evaluate(config, progress=progress)


def measure_efficiency(model: ReproModel, checkpoint: Path, folder: ModelFolder) -> dict[str, Any]:
    """Table III's figures of one model, written to ``efficiency.json``.

    Parameters of the network; training frames and minutes per epoch (the mean over the run's
    epochs) from its ``metrics.jsonl``; inference seconds per frame as the paper measures it:
    the mean over 100 single frames (after 10 of warm-up), on one thread.
    """
    from pcsg_bench.reproduce.efficiency import inference_seconds_per_frame

    if folder.efficiency.is_file():
        return json.loads(folder.efficiency.read_text(encoding="utf-8"))
    records = [
        json.loads(line)
        for line in (folder.train / "metrics.jsonl").read_text(encoding="utf-8").splitlines()
    ]
    params, seconds = inference_seconds_per_frame(checkpoint)
    doc = {
        "model": model.name,
        "checkpoint": checkpoint.name,  # best or last, of this model's train/
        "params": params,
        "training_frames": records[0]["train_samples"],
        "minutes_per_epoch": sum(r["train_time_s"] for r in records) / len(records) / 60.0,
        "inference_s_per_frame": seconds,
    }
    write_json_atomic(folder.efficiency, doc)
    return doc
