"""``collect --backend ray`` on a real Ray cluster: the bytes of a local collection, whatever dies.

The commands run as users run them and connect to the test session's 2-CPU cluster
(``--ray-address``); the reference is the same collection run locally.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.ray_cluster import kill_a_task_worker
from tests.reliability.test_kill_resume import _snapshot

ENV = {**os.environ, "PYTHONHASHSEED": "0"}
EPISODES = 4


def _collect(out, *extra: str) -> list[str]:
    return [
        *(sys.executable, "-m", "pcsg_bench.cli", "-q", "collect", "--suite", "training"),
        *("--episodes", str(EPISODES), "--workers", "2", "--sensors", "small"),
        *("--out", str(out), *extra),
    ]


def _ray(address: str, out, *extra: str) -> list[str]:
    return _collect(out, "--backend", "ray", "--ray-address", address, *extra)


@pytest.fixture(scope="module")
def local_dataset(tmp_path_factory):
    """The files of the collection run locally."""
    out = tmp_path_factory.mktemp("local") / "data"
    subprocess.run(_collect(out), check=True, env=ENV)
    return _snapshot(out)


def test_a_ray_collection_with_a_killed_worker_gives_the_local_dataset(
    tmp_path, ray_address, local_dataset
):
    out = tmp_path / "ray"
    driver = subprocess.Popen(_ray(ray_address, out), env=ENV)
    kill_a_task_worker("pcsg-bench collect", driver)
    assert driver.wait(timeout=300) == 0
    assert _snapshot(out) == local_dataset
    assert len(local_dataset["files"]) == EPISODES


@pytest.mark.slow  # ~18 s; the killed-worker case runs by default
def test_a_killed_ray_collection_resumes_to_the_local_dataset(tmp_path, ray_address, local_dataset):
    out = tmp_path / "ray"
    driver = subprocess.Popen(_ray(ray_address, out), env=ENV, start_new_session=True)
    deadline = time.time() + 180
    while time.time() < deadline and driver.poll() is None:
        if len(list((out / "episodes").glob("*.npz"))) >= 1:
            break
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    partial = len(list((out / "episodes").glob("*.npz")))
    assert 1 <= partial < EPISODES, f"expected a partial collection, found {partial} episodes"
    subprocess.run(_ray(ray_address, out, "--resume"), check=True, env=ENV)
    assert _snapshot(out) == local_dataset
