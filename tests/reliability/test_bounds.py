"""Counts beyond any real run are refused before work, in one line naming the limit."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pcsg_bench.cli import main
from pcsg_bench.core.bounds import (
    MAX_EPISODES,
    MAX_EPOCHS,
    MAX_FRAMES,
    MAX_RL_STEPS,
    MAX_SUITE_ROUTES,
    MAX_TOWN_GRID,
    MAX_VIDEO_STEPS,
)


def _refused(argv: list[str], capsys: pytest.CaptureFixture, limit: int) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"over the limit of {limit:,}" in err, err


@pytest.mark.parametrize(
    ("argv", "limit"),
    [
        (["collect", "--suite", "smoke", "--episodes", str(10**12)], MAX_EPISODES),
        (["collect", "--suite", "smoke", "--frames", str(10**14)], MAX_FRAMES),
        (["train", "--data", "d", "--epochs", str(10**12)], MAX_EPOCHS),
        (["rl", "train", "--steps", str(10**12)], MAX_RL_STEPS),
        (["render", "--route", "smoke/stop-right", "--max-steps", str(10**9)], MAX_VIDEO_STEPS),
        (
            [
                "suite",
                "generate",
                "--routes",
                str(10**12),
                "--town-seed",
                "3",
                "--length",
                "100-200",
            ],
            MAX_SUITE_ROUTES,
        ),
    ],
    ids=[
        "collect-episodes",
        "collect-frames",
        "train-epochs",
        "rl-steps",
        "render",
        "suite-routes",
    ],
)
def test_huge_counts_on_the_command_line_are_refused_before_any_work(
    argv: list[str], limit: int, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / {"suite": "out.json", "render": "out.mp4"}.get(argv[0], "out")
    _refused([*argv, "--out", str(out)], capsys, limit)
    assert not out.exists()  # nothing half-made


def test_a_suite_file_with_a_huge_town_grid_is_refused_and_leaves_no_lock(tmp_path, capsys):
    from pcsg_bench.envs.suites.files import save_suite
    from pcsg_bench.envs.suites.generation import generate_suite

    path = save_suite(tmp_path / "suite.json", generate_suite(9, 1, (150.0, 300.0), name="huge"))
    doc = json.loads(path.read_text())
    doc["town"]["columns"] = 10**9
    path.write_text(json.dumps(doc))
    _refused(["routes", "list", "--suite", str(path)], capsys, MAX_TOWN_GRID)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["suite.json"]


def test_a_sac_buffer_beyond_the_available_memory_is_refused_before_the_run_folder(
    tmp_path, capsys
):
    out = tmp_path / "sac"
    argv = ["rl", "train", "--algo", "sac", "--sensors", "small", "--buffer-size", str(10**9)]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "GiB for SAC's replay buffer" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_dagger_counts_are_bounded(tmp_path):
    from pcsg_bench.core.bounds import MAX_DAGGER_ITERATIONS
    from pcsg_bench.expert.dagger import DaggerConfig
    from tests.agents.test_training import write_tiny_dataset

    data = write_tiny_dataset(tmp_path / "tiny", frames=4)
    init = tmp_path / "init"
    init.mkdir()
    (init / "config.json").write_text("{}")
    with pytest.raises(ValueError, match=f"over the limit of {MAX_DAGGER_ITERATIONS:,}"):
        DaggerConfig(data=str(data), init=str(init), out=str(tmp_path / "o"), iterations=10**9)
    with pytest.raises(ValueError, match=f"over the limit of {MAX_FRAMES:,}"):
        DaggerConfig(data=str(data), init=str(init), out=str(tmp_path / "o"), frames=10**12)
