"""``pcsg-bench rl train`` and ``evaluate --agent sb3``: the README's RL commands, tiny budgets."""

from __future__ import annotations

import json

import pytest

from pcsg_bench.cli import main


def test_rl_train_then_evaluate_with_the_sb3_agent(tmp_path, capsys):
    run = tmp_path / "ppo"
    args = ["rl", "train", "--algo", "ppo", "--sensors", "small", "--steps", "512"]
    args += ["--n-steps", "128", "--batch-size", "64"]
    assert main([*args, "--envs", "2", "--out", str(run), "--quiet"]) == 0
    assert "model:" in capsys.readouterr().out
    assert json.loads((run / "rl_env.json").read_text())["env"]["sensors"] == "small"
    ev = tmp_path / "eval"
    # One short smoke route (the untrained policy drives until the route times out).
    cmd = ["evaluate", "--routes", "smoke", "--agent", "sb3", "--checkpoint", str(run)]
    assert (
        main([*cmd, "--route", "smoke/signal-left", "--seeds", "1", "--out", str(ev), "--quiet"])
        == 0
    )
    doc = json.loads((ev / "results.json").read_text())
    records = doc["_checkpoint"]["records"]
    assert len(records) == 1 and records[0]["meta"]["duration_game"] > 0
    assert doc["meta"]["label"] == "sb3@ppo"


def test_rl_train_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert main(["rl", "train", "--out", str(tmp_path / "r"), "--steps", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "steps" in err[0]


def test_sensors_none_means_the_measurement_vector(tmp_path):
    run = tmp_path / "v"
    cmd = ["rl", "train", "--sensors", "none", "--steps", "64", "--envs", "1", "--n-steps", "64"]
    assert main([*cmd, "--eval-every", "0", "--out", str(run), "--quiet"]) == 0
    assert json.loads((run / "rl_env.json").read_text())["env"]["sensors"] is None


@pytest.mark.parametrize("command", [["rl", "--help"], ["rl", "train", "--help"]])
def test_help_has_examples(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main(command)
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_evaluate_sb3_without_a_checkpoint_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "ev"
    assert main(["evaluate", "--routes", "smoke", "--agent", "sb3", "--out", str(out)]) == 2
    assert "needs --checkpoint" in capsys.readouterr().err
    assert not out.exists()
