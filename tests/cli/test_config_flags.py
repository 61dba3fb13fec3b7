"""Flags derived from config dataclasses: names, defaults, types, choices and help."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields

import pytest

from pcsg_bench.agents.training import TrainConfig
from pcsg_bench.cli import build_parser
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args, field_docs
from pcsg_bench.envs.sensors.presets import SENSOR_PRESETS
from pcsg_bench.expert.recorder import CollectConfig
from pcsg_bench.leaderboard.evaluator import EvalConfig


@dataclass(frozen=True)
class _Demo:
    """A demo config.

    Attributes:
        out: Output ``dir``, see ``count``.
        count: How many [-]; a long
            description on two lines.
        rate: A rate [1/s].
        names: Some names.
        fast: Go fast [bool].
        verbose: Talk.
        label: An optional label.
    """

    out: str
    count: int = 3
    rate: float = 0.5
    names: tuple[str, ...] | None = None
    fast: bool = False
    verbose: bool = True
    label: str | None = None


def _parser(**kwargs) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, _Demo, **kwargs)
    return parser


def test_field_docs_joins_continuation_lines() -> None:
    docs = field_docs(_Demo)
    assert list(docs) == [f.name for f in fields(_Demo)]
    assert docs["count"] == "How many [-]; a long description on two lines."


def test_flags_follow_the_fields() -> None:
    parser = _parser()
    ns = parser.parse_args(["--out", "O"])
    assert config_from_args(_Demo, ns) == _Demo(out="O")
    ns = parser.parse_args(
        "--out O --count 4 --rate 2 --names a b --fast --no-verbose --label x".split()
    )
    assert config_from_args(_Demo, ns) == _Demo("O", 4, 2.0, ("a", "b"), True, False, "x")
    with pytest.raises(SystemExit):
        parser.parse_args([])  # --out has no default: required
    text = parser.format_help()
    assert "how many; a long description on two lines (default: 3)" in text
    assert "output dir, see --count" in text and "go fast\n" in text and "[bool]" not in text


def test_flag_overrides_and_one_of_groups() -> None:
    parser = _parser(
        flags={"count": Flag(choices=(1, 2)), "names": Flag(name="--name", action="append")},
        exclude=("label",),
        one_of=[("rate", "fast")],
    )
    ns = parser.parse_args("--out O --count 2 --name a --name b --fast".split())
    assert config_from_args(_Demo, ns) == _Demo("O", 2, names=("a", "b"), fast=True)
    for bad in ("--out O --count 3 --fast", "--out O --label x --fast", "--out O"):
        with pytest.raises(SystemExit):
            parser.parse_args(bad.split())


def test_undocumented_or_unparsable_fields_are_refused() -> None:
    @dataclass
    class Bad:
        """No attributes section."""

        x: int = 0

    with pytest.raises(TypeError, match=r"Bad\.x has no entry"):
        add_config_arguments(argparse.ArgumentParser(), Bad)
    with pytest.raises(TypeError, match="model_overrides"):
        add_config_arguments(argparse.ArgumentParser(), TrainConfig)


@pytest.mark.parametrize(
    ("argv", "config"),
    [
        (["collect", "--episodes", "2", "--out", "D"], CollectConfig(out="D", episodes=2)),
        (["evaluate", "--agent", "expert", "--out", "O"], EvalConfig(agent="expert", out="O")),
        (["train", "--data", "D", "--out", "R"], TrainConfig(data="D", out="R")),
    ],
)
def test_command_defaults_are_the_config_defaults(argv: list[str], config) -> None:
    assert config_from_args(type(config), build_parser().parse_args(argv)) == config


def test_sensor_choices_come_from_the_preset_registry() -> None:
    parser = build_parser()
    for command in (["collect", "--episodes", "1", "--out", "D"], ["render", "--out", "x.mp4"]):
        for name in SENSOR_PRESETS:
            assert parser.parse_args([*command, "--sensors", name]).sensors == name
