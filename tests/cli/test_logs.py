"""Logging of the CLI: results on stdout, log lines on stderr, -q / -v set the level."""

from __future__ import annotations

import logging

import pytest

from pcsg_bench.cli import main
from pcsg_bench.cli.logs import ROOT_LOGGER


@pytest.fixture(autouse=True)
def _restore_level():
    logger = logging.getLogger(ROOT_LOGGER)
    level = logger.level
    yield
    logger.setLevel(level)


def _generate(tmp_path, *flags: str) -> list[str]:
    out = tmp_path / f"s{len(flags)}{''.join(flags)}.json"
    return [
        "suite",
        "generate",
        "--town-seed",
        "3",
        "--routes",
        "1",
        "--length",
        "200-300",
        "--out",
        str(out),
        *flags,
    ]


def test_hints_are_logged_on_stderr_and_quiet_drops_them(tmp_path, capsys):
    assert main(_generate(tmp_path)) == 0
    captured = capsys.readouterr()
    assert "1 routes" in captured.out and "evaluate on it:" in captured.err
    assert main(_generate(tmp_path, "--quiet")) == 0
    captured = capsys.readouterr()
    assert "1 routes" in captured.out and captured.err == ""


def test_verbose_sets_debug_and_the_flags_exclude_each_other(tmp_path, capsys):
    assert main(_generate(tmp_path, "-v")) == 0
    assert logging.getLogger(ROOT_LOGGER).level == logging.DEBUG
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(_generate(tmp_path, "-q", "-v"))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not allowed with" in err[0]


def test_the_flags_work_before_the_command_too(tmp_path, capsys):
    assert main(["--quiet", *_generate(tmp_path)]) == 0
    assert capsys.readouterr().err == ""
