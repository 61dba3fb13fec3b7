"""``scripts/diagnose_standstill.py``: the learner's and the expert's view of a standstill."""

import json
from pathlib import Path

import pytest

from pcsg_bench.agents.training import TrainConfig, train
from tests.agents.test_training import write_tiny_dataset
from tests.scripts.script_module import load_script


def _script():
    return load_script("diagnose_standstill")


def test_reports_each_standing_time_with_the_experts_view(tmp_path: Path) -> None:
    data = write_tiny_dataset(tmp_path / "data", episodes_per_town=1, frames=8)
    run = tmp_path / "run"
    train(
        TrainConfig(data=str(data), out=str(run), epochs=1, batch_size=4, progress=False, threads=1)
    )
    script = _script()
    out = tmp_path / "diag"
    # The ego starts at rest, so an untrained model stands from the first step.
    assert (
        script.main(
            [
                "--checkpoint",
                str(run / "best"),
                "--route",
                "smoke/signal-left",
                "--at",
                "0.5",
                "1",
                "--pictures-at",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    lines = [json.loads(x) for x in (out / "reports.jsonl").read_text().splitlines()]
    assert [r["standing_s"] for r in lines] == [0.5, 1.0]
    for r in lines:
        assert len(r["waypoints"]) == 4 and len(r["expert_action"]) == 3
        assert r["brake"] == (r["desired_speed"] < 0.4) or r["brake"]
        assert abs(sum(r["light_probs"]) - 1) < 1e-2
    assert (out / "rgb.png").stat().st_size > 0 and (out / "lidar.png").stat().st_size > 0


def test_a_route_without_an_id_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        _script().main(["--checkpoint", str(tmp_path), "--route", "smoke", "--out", str(tmp_path)])
