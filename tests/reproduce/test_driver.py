"""``pcsg-bench reproduce``: the whole pipeline on the smoke protocol, resumed without redoing."""

import json
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.reproduce.driver import reproduce
from pcsg_bench.reproduce.evidence import export_evidence
from pcsg_bench.reproduce.protocol import PROTOCOLS
from pcsg_bench.reproduce.tables import write_tables

SMOKE = PROTOCOLS["smoke"]


def test_tables_hold_finished_evaluations_and_list_the_rest(tmp_path):
    evaluate(
        EvalConfig(routes="smoke", agent="expert", out=str(tmp_path / "models/pcsg/eval")),
        progress=False,
    )
    path = write_tables(replace(SMOKE, models=None), tmp_path)  # every model of the tables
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
    # The smoke protocol's own models: only its unfinished ones are pending; its timeout is named.
    text = write_tables(SMOKE, tmp_path).read_text()
    doc = json.loads((tmp_path / "tables.json").read_text())
    assert doc["I"]["pending"] == ["late_fusion"] and doc["II"]["pending"] == []
    assert "trains only pcsg, late_fusion" in text and "Blocked timeout 20 s" in text


def test_the_evidence_is_the_small_files_in_the_same_layout(tmp_path):
    run, dest = tmp_path / "run", tmp_path / "evidence"
    files = {
        "reproduce.json": b"{}",
        "tables.md": b"# t",
        "data/info.json": b"{}",
        "data/episodes/e0.npz": b"big",
        "models/pcsg/efficiency.json": b"{}",
        "models/pcsg/eval/results.json": b"{}",
        "models/pcsg/val-best/results.json": b"{}",
        "models/pcsg/train/metrics.jsonl": b"{}",
        "models/pcsg/train/best/model.pt": b"weights",
        "models/pcsg/train/training_state.pt": b"state",
    }
    for name, data in files.items():
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        (run / name).write_bytes(data)
    written = export_evidence(run, dest)
    copied = {p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file()}
    assert copied == {n for n in files if not n.endswith((".npz", ".pt"))}
    assert sorted(written) == sorted(dest / n for n in copied)
    assert export_evidence(run, dest) == []  # unchanged files are not rewritten
    (run / "tables.md").write_bytes(b"# t2")
    assert export_evidence(run, dest) == [dest / "tables.md"]
    assert (dest / "tables.md").read_bytes() == b"# t2"
    with pytest.raises(FileNotFoundError, match="not a reproduction folder"):
        export_evidence(tmp_path / "missing", dest)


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
    evidence = tmp_path / "evidence"
    tables = reproduce(SMOKE, out, only=("pcsg",), progress=False, export=evidence)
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
    assert (evidence / "models/pcsg/eval/results.json").read_bytes() == before[0]
    assert (evidence / "tables.md").read_bytes() == before[1]
    # A finished model needs no checkpoint to be skipped (its evidence copied back from git).
    for heavy in folder.rglob("*.pt"):
        heavy.unlink()
    reproduce(SMOKE, out, only=("pcsg",), resume=True, progress=False)
    assert (results.read_bytes(), tables.read_bytes()) == before
    with pytest.raises(ValueError, match="another protocol"):
        reproduce(PROTOCOLS["cpu"], out, only=("pcsg",), resume=True, progress=False)


@pytest.mark.slow
def test_the_smoke_protocol_runs_its_models_in_two_minutes(tmp_path):
    """Issue 30's bound: the whole smoke reproduction (collect, train, choose, evaluate, tables)."""
    t0 = time.perf_counter()
    tables = reproduce(SMOKE, tmp_path / "repro", progress=False)
    elapsed = time.perf_counter() - t0
    doc = json.loads((tmp_path / "repro" / "tables.json").read_text())
    assert set(doc["I"]["rows"]) == {"pcsg", "late_fusion"} and doc["I"]["pending"] == []
    info = json.loads((tmp_path / "repro" / "data" / "info.json").read_text())
    assert SMOKE.frames <= info["totals"]["frames"] < 2 * SMOKE.frames  # whole smoke episodes
    assert tables.is_file() and elapsed <= 120, f"{elapsed:.0f} s"
