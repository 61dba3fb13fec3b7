"""``--resume`` where there is nothing to resume: every command starts a new run, with a note."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from pcsg_bench.cli import main
from tests.agents.test_training import write_tiny_dataset

NOTE = "--resume: nothing to resume in"


def _resume_fresh(args: list[str], out: Path, capsys: pytest.CaptureFixture) -> None:
    assert main([*args, "--out", str(out), "--resume"]) == 0
    err = capsys.readouterr().err
    assert f"warning: {NOTE} {out}" in err  # the CLI prints the note on stderr


def test_collect_resume_of_a_missing_folder_collects(tmp_path, capsys):
    out = tmp_path / "data"
    args = ["collect", "--suite", "smoke", "--frames", "20", "--sensors", "small", "--quiet"]
    _resume_fresh(args, out, capsys)
    assert (out / "info.json").is_file()


def test_evaluate_resume_of_a_missing_folder_evaluates(tmp_path, capsys):
    out = tmp_path / "ev"
    args = ["evaluate", "--routes", "smoke", "--route", "smoke/stop-right", "--agent", "expert"]
    _resume_fresh([*args, "--quiet"], out, capsys)
    assert (out / "results.json").is_file()


def test_train_resume_of_a_missing_folder_trains(tmp_path, capsys):
    data = write_tiny_dataset(tmp_path / "tiny", frames=4)
    out = tmp_path / "run"
    args = ["train", "--data", str(data), "--epochs", "1", "--batch-size", "4", "--no-progress"]
    _resume_fresh(args, out, capsys)
    assert (out / "best" / "config.json").is_file()


def test_rl_train_resume_of_a_missing_folder_trains(tmp_path, capsys):
    out = tmp_path / "rl"
    args = ["rl", "train", "--steps", "128", "--envs", "2", "--n-steps", "64", "--batch-size", "64"]
    _resume_fresh([*args, "--eval-every", "0", "--sensors", "none", "--no-progress"], out, capsys)
    assert (out / "model.zip").is_file()


def test_dagger_resume_of_a_missing_folder_opens_a_new_run(tmp_path, caplog):
    from pcsg_bench.expert.dagger import DaggerConfig, _open_state

    caplog.set_level(logging.WARNING, logger="pcsg_bench")
    data = write_tiny_dataset(tmp_path / "tiny", frames=4)
    init = tmp_path / "init"
    init.mkdir()
    (init / "config.json").write_text("{}")
    out = tmp_path / "dagger"
    config = DaggerConfig(data=str(data), init=str(init), out=str(out), resume=True)
    state = _open_state(config, out)
    assert state["iterations"] == {} and (out / "dagger.json").is_file()
    assert NOTE in caplog.text
