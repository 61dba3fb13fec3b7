"""Kill -9 mid-run, then ``--resume``: collect and evaluate end byte-identical to an uninterrupted
run (the collector and its workers, or the evaluator, are killed as a process group)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pcsg_bench.leaderboard.results import load_results
from tests.leaderboard.test_evaluator import strip


def _collect_cmd(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "pcsg_bench.cli",
        "collect",
        "--suite",
        "training",
        "--episodes",
        "4",
        "--workers",
        "2",
        "--sensors",
        "small",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def _snapshot(root: Path) -> dict:
    files = {p.name: p.read_bytes() for p in sorted((root / "episodes").glob("*.npz"))}
    info = json.loads((root / "info.json").read_text())
    stats = (root / "stats.json").read_bytes()
    return {"files": files, "info": info, "stats": stats}


def test_killed_collection_resumes_to_the_same_dataset(tmp_path):
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    full = tmp_path / "full"
    subprocess.run(_collect_cmd(full), check=True, env=env)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(_collect_cmd(killed), env=env, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        done = list((killed / "episodes").glob("*.npz")) if (killed / "episodes").exists() else []
        if len(done) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the collector and its workers, mid-way
    proc.wait()
    partial = len(list((killed / "episodes").glob("*.npz")))
    assert 2 <= partial < 4, f"expected a partial collection, found {partial} episodes"
    subprocess.run(_collect_cmd(killed, "--resume"), check=True, env=env)
    a, b = _snapshot(full), _snapshot(killed)
    assert a["files"] == b["files"]
    assert a["info"] == b["info"]
    assert a["stats"] == b["stats"]


def test_killed_evaluation_resumes_to_the_same_records(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "pcsg_bench.cli",
        "evaluate",
        "--routes",
        "smoke",
        "--agent",
        "expert",
        "--seeds",
        "3",
        "--quiet",
    ]
    full = tmp_path / "full"
    subprocess.run([*cmd, "--out", str(full)], check=True, capture_output=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [*cmd, "--out", str(killed)], start_new_session=True, stdout=subprocess.DEVNULL
    )
    results = killed / "results.json"
    deadline = time.time() + 120
    while time.time() < deadline:
        if results.exists():
            try:
                if len(json.loads(results.read_text())["_checkpoint"]["records"]) >= 2:
                    break
            except (json.JSONDecodeError, KeyError):
                pass
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(json.loads(results.read_text())["_checkpoint"]["records"])
    assert 2 <= partial < 6
    subprocess.run([*cmd, "--out", str(killed), "--resume"], check=True, capture_output=True)
    assert strip(load_results(full).records) == strip(load_results(killed).records)
