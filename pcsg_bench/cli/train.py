"""``pcsg-bench train``: train P-CSG or LateFusion on a dataset (flags from ``TrainConfig``)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from pcsg_bench.agents.model_kinds import MODEL_KINDS
from pcsg_bench.agents.pcsg.config import MEASUREMENT_INPUTS
from pcsg_bench.agents.train_config import (
    BEST_METRICS,
    DEVICES,
    MODEL_PRESETS,
    PRECISIONS,
    TrainConfig,
)
from pcsg_bench.cli.common import CLIError, add_command, seed_int
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args
from pcsg_bench.cli.paths import check_output

log = logging.getLogger(__name__)

__all__ = ["add_train_arguments", "register", "train_config_from_args"]

#: How the TrainConfig fields differ on the command line.
TRAIN_FLAGS = {
    "agent": Flag(choices=MODEL_KINDS),
    "preset": Flag(choices=MODEL_PRESETS),
    "best_metric": Flag(choices=BEST_METRICS),
    "val_towns": Flag(
        nargs="*",
        help="validation towns (default: the last town alphabetically; none given = no validation)",
    ),
    "progress": Flag(help="no progress bars or per-epoch summaries"),
    "seed": Flag(type=seed_int),
    "device": Flag(choices=DEVICES),
    "precision": Flag(choices=PRECISIONS),
    "measurements": Flag(choices=MEASUREMENT_INPUTS),
}
#: Fields set from Python only.
TRAIN_LIBRARY_ONLY = ("model_overrides",)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``train``."""
    tr = add_command(
        sub,
        "train",
        "train P-CSG or a Table I baseline on a dataset (CPU or GPU)",
        [
            "pcsg-bench train --agent pcsg --data data/small --preset small --epochs 10 --out runs/pcsg",
            "pcsg-bench train --agent pcsg --data data/small --no-penalty --out runs/pcsg-nopen",
            "pcsg-bench train --agent pcsg --data data/small --no-csg --out runs/pcsg-nocsg",
            "pcsg-bench train --agent pcsg --data data/small --measurements none --out runs/pcsg-nomeas",
            "pcsg-bench train --agent pcsg --data data/small --measurements none --brake-head "
            "--out runs/pcsg-brake",
            "pcsg-bench train --agent pcsg --data data/small --lambda-red 0.7 --out runs/pcsg-l07",
            "pcsg-bench train --agent late_fusion --data data/small --out runs/lf",
            "pcsg-bench train --agent transfuser --data data/small --out runs/transfuser",
            "pcsg-bench train --agent interfuser --data data/extra --out runs/interfuser",
            "pcsg-bench train --agent pcsg --data data/small --epochs 20 --out runs/pcsg --resume",
            "pcsg-bench train --agent pcsg --data data/small --eval-every 2 --eval-suite "
            "town05-short-like --eval-routes 4 --best-metric driving_score --out runs/pcsg-ds",
            "pcsg-bench train --agent pcsg --data data/small --precision bf16 --batch-size 64 "
            "--out runs/pcsg-bf16",
            "pcsg-bench train --agent pcsg --data data/small --ddp 2 --threads 1 --out runs/pcsg-ddp",
            "torchrun --nproc_per_node 4 -m pcsg_bench.cli train --data data/small --device cuda "
            "--out runs/pcsg-4gpu",
        ],
        _cmd_train,
    )
    add_train_arguments(tr)


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``pcsg-bench train`` options (one per :class:`TrainConfig` field) to ``parser``.

    ``train_config_from_args(**vars(ns))`` builds the config back, after removing the parser's
    own keys (e.g. the sub-command name).
    """
    add_config_arguments(parser, TrainConfig, flags=TRAIN_FLAGS, exclude=TRAIN_LIBRARY_ONLY)


def train_config_from_args(**kwargs: Any) -> TrainConfig:
    """Build a :class:`TrainConfig` from CLI-like keyword arguments.

    Arguments that are ``None`` take the field default, so a parsed namespace can be passed as
    ``**vars(ns)``; dashes in names are accepted (``lambda-red``). Unknown keys raise, so typos
    are caught: drop the parser's own keys (e.g. the sub-command) first.

    Raises:
        ValueError: On unknown keys or invalid values.
    """
    clean = {k.replace("-", "_"): v for k, v in kwargs.items() if v is not None}
    return TrainConfig.from_dict(clean)


def _cmd_train(args: argparse.Namespace) -> None:
    from pcsg_bench.agents.distributed import process_rank
    from pcsg_bench.agents.training import train

    config = config_from_args(TrainConfig, args)
    check_output(config.out, folder=True, kind="training run", existing_ok=config.resume)
    if not Path(config.data).is_dir():
        raise CLIError(
            f"--data {config.data} is not a dataset folder (make one with pcsg-bench collect)"
        )
    evaluator = None
    if config.eval_every:
        from pcsg_bench.leaderboard.checkpoint_eval import CheckpointEvaluator

        evaluator = CheckpointEvaluator.from_train_config(config)
    best = train(config, evaluator)
    if process_rank() != 0:
        return  # under torchrun: rank 0 reports
    print(f"best checkpoint: {best}")
    log.info(
        f"evaluate it with: pcsg-bench evaluate --routes town05-long-like --agent {config.agent} "
        f"--checkpoint {best} --out {Path(config.out).with_name(Path(config.out).name + '-eval')}"
    )
