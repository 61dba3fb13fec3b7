"""A real local Ray cluster for the ``--backend ray`` tests, and a way to kill its task workers.

The cluster runs in a process of its own (``ray.init(num_cpus=2)``, started once per test
session, stopped when the session ends), so the tests drive it as users do: ``pcsg-bench``
commands connect to it with ``--ray-address``, and the test process itself never becomes a Ray
driver except where a test asks for it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: The cluster process: starts Ray, prints the GCS address, runs until its stdin closes.
_HOLDER = """
import sys, ray
ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="ERROR")
print(ray.get_runtime_context().gcs_address, flush=True)
sys.stdin.read()
"""


@pytest.fixture(scope="session")
def ray_address():
    """The address of a 2-CPU Ray cluster on this machine (skips the test without Ray)."""
    pytest.importorskip("ray")
    proc = subprocess.Popen(
        [sys.executable, "-c", _HOLDER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        address = proc.stdout.readline().strip()
        assert address, "the Ray cluster did not start"
        yield address
    finally:
        proc.stdin.close()  # the holder returns and Ray shuts its cluster down
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def task_workers(task_name: str) -> list[int]:
    """Pids of the Ray worker processes running a task named ``task_name`` now.

    Ray titles a worker ``ray::<task name>`` while it runs a task (``ray::IDLE`` between tasks).
    """
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit() and _title(proc.name).startswith(f"ray::{task_name}"):
            pids.append(int(proc.name))
    return pids


def _title(pid: str) -> str:
    try:
        return (
            (Path("/proc") / pid / "cmdline").read_bytes().split(b"\0")[0].decode(errors="ignore")
        )
    except OSError:  # the process ended
        return ""


def kill_a_task_worker(task_name: str, driver: subprocess.Popen, timeout: float = 120.0) -> int:
    """SIGKILL one worker in the middle of a task named ``task_name``; its pid.

    Waits until such a task runs, lets it go half a second into its episode, checks that the
    worker still runs it, and kills it.

    Raises:
        AssertionError: No such task ran before ``timeout`` or before ``driver`` ended.
    """
    deadline = time.time() + timeout
    while time.time() < deadline and driver.poll() is None:
        pids = task_workers(task_name)
        if pids:
            time.sleep(0.5)  # into the episode
            if _title(str(pids[0])).startswith(f"ray::{task_name}"):
                os.kill(pids[0], signal.SIGKILL)
                return pids[0]
        time.sleep(0.05)
    raise AssertionError(f"no Ray task {task_name!r} was seen running")
