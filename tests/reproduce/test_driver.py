"""``pcsg-bench reproduce``: the whole pipeline on the smoke protocol, resumed without redoing."""

import json
import subprocess
import sys

import pytest

from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.reproduce.driver import reproduce
from pcsg_bench.reproduce.protocol import PROTOCOLS
from pcsg_bench.reproduce.tables import write_tables

SMOKE = PROTOCOLS["smoke"]


def test_tables_hold_finished_evaluations_and_list_the_rest(tmp_path):
    evaluate(
        EvalConfig(routes="smoke", agent="expert", out=str(tmp_path / "models/pcsg/eval")),
        progress=False,
    )
    path = write_tables(SMOKE, tmp_path)
    text = path.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| P-CSG (ours) | 2 × 1"))
    assert "| 100.00 ± — | 100.00 ± — | 1.00 ± — |" in row
    doc = json.loads((tmp_path / "tables.json").read_text())
    assert doc["I"]["rows"]["pcsg"]["results"] == "models/pcsg/eval/results.json"
    assert doc["I"]["rows"]["pcsg"]["driving_score"]["mean"] == 100.0
    assert "transfuser" in doc["I"]["pending"] and "no_csg" in doc["II"]["pending"]
    assert doc["III"]["pending"] == ["pcsg", "transfuser_plus", "interfuser"]
    for name in ("I", "II"):  # P-CSG is a row of both
        assert f"![Table {name}](table_{name}.png)" in text
        assert (tmp_path / f"table_{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "* Dataset:" not in text and "* Machine:" in text  # no dataset in this folder


def test_the_cli_refuses_a_bad_protocol_and_model():
    for args, message in [
        (["--protocol", "cpx"], "invalid choice: 'cpx'"),
        (["--only", "pcgs"], "invalid choice: 'pcgs'"),
    ]:
        cmd = [sys.executable, "-m", "pcsg_bench.cli", "reproduce", "--out", "unused", *args]
        done = subprocess.run(cmd, capture_output=True, text=True)
        assert done.returncode == 2 and message in done.stderr


@pytest.mark.slow
def test_a_smoke_reproduction_resumes_without_redoing_anything(tmp_path):
    out = tmp_path / "repro"
    tables = reproduce(SMOKE, out, only=("pcsg",), progress=False)
    folder = out / "models" / "pcsg"
    choice = json.loads((folder / "choice.json").read_text())
    assert choice["chosen"] in ("best", "last") and choice["suite"] == "smoke"
    efficiency = json.loads((folder / "efficiency.json").read_text())
    assert efficiency["params"] > 1e6 and 0 < efficiency["inference_s_per_frame"] < 1
    results = folder / "eval" / "results.json"
    before = (results.read_bytes(), tables.read_bytes())
    with pytest.raises(FileExistsError, match="pass --resume"):
        reproduce(SMOKE, out, only=("pcsg",), progress=False)
    reproduce(SMOKE, out, only=("pcsg",), resume=True, progress=False)
    assert (results.read_bytes(), tables.read_bytes()) == before  # nothing driven again
    with pytest.raises(ValueError, match="another protocol"):
        reproduce(PROTOCOLS["cpu"], out, only=("pcsg",), resume=True, progress=False)
