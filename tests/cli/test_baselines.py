"""Every Table I baseline trains with ``pcsg-bench train`` and drives with ``pcsg-bench evaluate``.

One small dataset with the optional labels is collected once; each baseline trains one epoch of
its ``small`` preset on it (CLI) and drives a smoke route in closed loop from the checkpoint for
40 steps (library). ``pcsg-bench evaluate`` then scores each checkpoint on a whole smoke route:
an untrained model waits for the route's timeout (≈ 40 s of wall time each), so that round trip
runs under the ``slow`` marker (the default run evaluates a P-CSG checkpoint during ``train
--eval-every`` in ``tests/cli/test_cli.py``, and drives every baseline's agent, InterFuser's own
class included, here for 40 steps).
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from pcsg_bench.agents.registry import make_agent
from pcsg_bench.cli import main
from pcsg_bench.rollout import run_episode

#: The paper's baselines beside P-CSG and LateFusion (whose CLI round trip tests/cli/test_cli.py has).
BASELINES = ("transfuser", "geometric_fusion", "transfuser_plus", "interfuser")


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("baselines") / "data"
    argv = ["collect", "--suite", "smoke", "--episodes", "1", "--sensors", "small"]
    assert main([*argv, "--extra-labels", "--out", str(root), "--quiet"]) == 0
    return root


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("runs")


def trained(agent: str, data: Path, runs: Path) -> Path:
    """The ``best`` checkpoint of a one-epoch ``small`` run of ``agent`` (trained once)."""
    run = runs / agent
    if not (run / "best" / "config.json").exists():
        train = ["train", "--agent", agent, "--data", str(data), "--preset", "small"]
        train += ["--epochs", "1", "--batch-size", "8", "--out", str(run), "--val-towns"]
        assert main([*train, "--no-progress"]) == 0
    return run / "best"


@pytest.mark.parametrize("agent", BASELINES)
def test_train_one_epoch_then_drive_the_checkpoint(agent: str, data: Path, runs: Path) -> None:
    best = trained(agent, data, runs)
    config = json.loads((best / "config.json").read_text())
    assert config["kind"] == agent and config["config"]["sensor_preset"] == "small"
    driver = make_agent(agent, checkpoint=str(best))
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors=driver.sensors, max_episode_steps=40)
    try:
        result = run_episode(env, driver, seed=0, route="smoke/signal-left")
    finally:
        env.close()
    assert result.error is None, result.error
    assert 1 <= result.steps <= 40 and result.route_id == "smoke/signal-left"
    assert 0.0 <= result.summary["route_completion"] <= 100.0
    assert driver.last_waypoints is not None and np.isfinite(driver.last_waypoints).all()


@pytest.mark.slow
@pytest.mark.parametrize("agent", BASELINES)
def test_evaluate_scores_the_checkpoint(
    agent: str, data: Path, runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    best = trained(agent, data, runs)
    evaluate = ["evaluate", "--routes", "smoke", "--route", "smoke/signal-left", "--agent", agent]
    evaluate += ["--checkpoint", str(best), "--out", str(tmp_path / "ev"), "--quiet"]
    assert main(evaluate) == 0
    results = json.loads((tmp_path / "ev" / "results.json").read_text())
    records = results["_checkpoint"]["records"]
    assert [r["route_id"] for r in records] == ["smoke/signal-left"]
    assert 0.0 <= records[0]["scores"]["score_composed"] <= 100.0
    assert agent in capsys.readouterr().out
