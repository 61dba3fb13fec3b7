"""``pcsg-bench train`` flags: one per TrainConfig field, parsed back into the config."""

from __future__ import annotations

import pytest

from pcsg_bench.agents.model_kinds import MODEL_KINDS
from pcsg_bench.agents.training import TrainConfig
from pcsg_bench.cli import build_parser
from pcsg_bench.cli.config_flags import config_from_args
from pcsg_bench.cli.train import add_train_arguments, train_config_from_args


def test_cli_arguments_build_the_config() -> None:
    import argparse

    parser = argparse.ArgumentParser()
    add_train_arguments(parser)
    ns = parser.parse_args(
        "--agent pcsg --data D --preset small --epochs 3 --out R --no-penalty --resume".split()
    )
    c = train_config_from_args(**vars(ns))
    assert (c.agent, c.data, c.out, c.epochs, c.no_penalty, c.resume) == (
        "pcsg",
        "D",
        "R",
        3,
        True,
        True,
    )
    assert c.batch_size == 32 and c.lr == 1e-4 and c.val_towns is None and c.progress
    ns = parser.parse_args("--data D --out R --lambda-red 0.3 --val-towns".split())
    c = train_config_from_args(**vars(ns))
    assert c.lambda_red == 0.3 and c.val_towns == () and not c.no_csg
    with pytest.raises(ValueError, match="unknown TrainConfig fields"):
        train_config_from_args(data="D", out="R", lamda_red=0.3)


def test_train_flags_default_to_the_config_defaults() -> None:
    ns = build_parser().parse_args(["train", "--data", "D", "--out", "R"])
    assert config_from_args(TrainConfig, ns) == TrainConfig(data="D", out="R")
    assert train_config_from_args(
        **{k: v for k, v in vars(ns).items() if k not in ("command", "func")}
    ) == TrainConfig(data="D", out="R")


def test_agent_choices_are_the_model_kinds(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "--data", "D", "--out", "R", "--agent", "nope"])
    err = capsys.readouterr().err
    assert all(kind in err for kind in MODEL_KINDS)
