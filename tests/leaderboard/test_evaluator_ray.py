"""``evaluate --backend ray`` on a real Ray cluster: the records of a local run, whatever dies.

The commands run as users run them (``python -m pcsg_bench.cli``) and connect to the test
session's 2-CPU cluster (``--ray-address``); the reference is the same evaluation run locally.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from pcsg_bench.core.content_hash import content_hash
from pcsg_bench.leaderboard.evaluator import EvalConfig, _check_checkpoint, evaluate
from pcsg_bench.leaderboard.results import load_results
from tests.leaderboard.test_evaluator import strip
from tests.ray_cluster import kill_a_task_worker

EVALUATE = [sys.executable, "-m", "pcsg_bench.cli", "-q", "evaluate", "--agent", "expert"]
SHORT_ROUTES = ["--routes", "town05-short-like"] + [
    a for k in range(3) for a in ("--route", f"town05-short-like/{k:02d}")
]


def _ray(address: str, out, *extra: str) -> list[str]:
    return [*EVALUATE, *extra, "--out", str(out), "--backend", "ray", "--ray-address", address]


def _records(out) -> list[dict]:
    return strip(load_results(out / "results.json").records)


def _local(tmp_path, name: str, **kwargs) -> list[dict]:
    out = tmp_path / name
    evaluate(EvalConfig(agent="expert", out=str(out), **kwargs), progress=False)
    return _records(out)


@pytest.fixture(scope="module")
def local_smoke(tmp_path_factory) -> list[dict]:
    """The records of the smoke routes × 2 seeds evaluated locally."""
    return _local(tmp_path_factory.mktemp("local"), "smoke", routes="smoke", seeds=2)


def test_a_ray_evaluation_gives_the_local_records(tmp_path, ray_address, local_smoke):
    out = tmp_path / "ray"
    cmd = _ray(ray_address, out, "--routes", "smoke", "--seeds", "2", "--workers", "2")
    subprocess.run(cmd, check=True, capture_output=True)
    assert len(local_smoke) == 4
    assert _records(out) == local_smoke


@pytest.mark.slow  # ~13 s; the Ray records equality is in the default run
def test_a_killed_ray_worker_is_retried_and_the_records_are_the_same(tmp_path, ray_address):
    route_ids = tuple(f"town05-short-like/{k:02d}" for k in range(3))
    local = _local(tmp_path, "local", routes="town05-short-like", route_ids=route_ids)
    out = tmp_path / "ray"
    driver = subprocess.Popen(
        _ray(ray_address, out, *SHORT_ROUTES, "--workers", "2"), stdout=subprocess.DEVNULL
    )
    kill_a_task_worker("pcsg-bench evaluate", driver)
    assert driver.wait(timeout=300) == 0
    assert _records(out) == local
    assert all(r["status"] == "Completed" for r in local)


@pytest.mark.slow  # ~20 s; the local resume is in the default run (tests/reliability)
def test_a_killed_ray_driver_resumes_to_the_same_records(tmp_path, ray_address, local_smoke):
    out = tmp_path / "ray"
    cmd = _ray(ray_address, out, "--routes", "smoke", "--seeds", "2", "--workers", "1")
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, start_new_session=True)
    results = out / "results.json"
    deadline = time.time() + 180
    while time.time() < deadline and driver.poll() is None:
        try:
            if len(json.loads(results.read_text())["_checkpoint"]["records"]) >= 2:
                break
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    partial = len(json.loads(results.read_text())["_checkpoint"]["records"])
    assert 2 <= partial < 4, f"expected a partial evaluation, found {partial} records"
    subprocess.run([*cmd, "--resume"], check=True, capture_output=True)
    assert _records(out) == local_smoke


def test_a_worker_refuses_a_checkpoint_other_than_the_planned_one(tmp_path):
    ckpt = tmp_path / "best"
    ckpt.mkdir()
    (ckpt / "model.pt").write_bytes(b"weights")
    planned = content_hash(ckpt)
    _check_checkpoint(str(ckpt), planned)  # the same files: fine
    (ckpt / "model.pt").write_bytes(b"other weights")
    with pytest.raises(ValueError, match="differs from the driver's"):
        _check_checkpoint(str(ckpt), planned)
    with pytest.raises(FileNotFoundError, match="every Ray node needs it at the same path"):
        _check_checkpoint(str(tmp_path / "elsewhere"), planned)
