"""``pcsg-bench dagger``: iterated on-policy relabelling by the expert (flags from ``DaggerConfig``)."""

from __future__ import annotations

import argparse
import dataclasses

from pcsg_bench.agents.train_config import PRECISIONS
from pcsg_bench.cli.common import add_command, positive_int, seed_int
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args
from pcsg_bench.cli.logs import is_quiet
from pcsg_bench.cli.paths import check_output
from pcsg_bench.expert.dagger import DaggerConfig

__all__ = ["register"]

#: How the DaggerConfig fields differ on the command line.
DAGGER_FLAGS = {
    "frames": Flag(type=positive_int),
    "episodes": Flag(type=positive_int),
    "workers": Flag(type=positive_int),
    "seed": Flag(type=seed_int),
    "precision": Flag(choices=PRECISIONS),
    "progress": Flag(help="no progress bars"),
    "val_towns": Flag(
        nargs="*",
        help="validation towns (default: the last town alphabetically; none given = no validation)",
    ),
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dagger``."""
    dag = add_command(
        sub,
        "dagger",
        "DAgger: the model drives, the expert labels its states, retrain on the aggregate",
        [
            "pcsg-bench dagger --data data/expert --init runs/pcsg/best --iterations 2 "
            "--frames 10000 --epochs 3 --out runs/pcsg-dagger",
            "pcsg-bench dagger --data data/expert --init runs/pcsg/best --beta 0 --critical-only "
            "--out runs/pcsg-darb",
            "pcsg-bench dagger --data data/expert --init runs/pcsg/best --out runs/pcsg-dagger "
            "--iterations 3 --resume",
        ],
        _cmd_dagger,
    )
    add_config_arguments(dag, DaggerConfig, flags=DAGGER_FLAGS)


def _cmd_dagger(args: argparse.Namespace) -> None:
    from pcsg_bench.expert.dagger import dagger

    config = config_from_args(DaggerConfig, args)
    check_output(config.out, folder=True, kind="DAgger run", existing_ok=config.resume)
    if is_quiet(args):
        config = dataclasses.replace(config, progress=False)
    best = dagger(config)
    print(f"best checkpoint of the last iteration: {best}")
