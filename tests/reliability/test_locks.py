"""One writer per output folder: a second evaluate fails at once; the lock never outlives its run."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pcsg_bench.core.locks import LOCK_FILENAME, OWNER_FILENAME, OutputLockedError, output_lock
from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.leaderboard.results import load_results

HOLD = (
    "import sys, time; from pcsg_bench.core.locks import output_lock\n"
    "with output_lock(sys.argv[1], 'test'):\n    print('locked', flush=True); time.sleep(60)\n"
)


def _wait_for(path: Path, proc: subprocess.Popen, limit_s: float = 60.0) -> None:
    deadline = time.monotonic() + limit_s
    while not path.exists():
        assert proc.poll() is None, "the first run ended before taking the lock"
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


def test_a_second_evaluate_on_one_folder_fails_at_once_and_the_first_completes(tmp_path):
    out = tmp_path / "ev"
    cmd = [sys.executable, "-m", "pcsg_bench.cli", "evaluate", "--routes", "smoke"]
    cmd += ["--agent", "random", "--out", str(out), "--quiet"]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for(out / OWNER_FILENAME, first)
        start = time.monotonic()
        with pytest.raises(OutputLockedError) as info:
            evaluate(EvalConfig(routes="smoke", agent="expert", out=str(out)), progress=False)
        assert time.monotonic() - start < 1.0
        message = str(info.value)
        assert str(out) in message and f"process {first.pid}" in message and "\n" not in message
        assert first.wait(timeout=300) == 0, first.stderr.read().decode()
    finally:
        first.kill()
        first.wait()
    records = load_results(out).records
    assert len(records) == 2 and {r.agent for r in records} == {"random"}
    assert not (out / OWNER_FILENAME).exists()


def test_the_lock_is_released_on_exceptions_and_a_killed_holder_never_blocks(tmp_path):
    with pytest.raises(RuntimeError, match="inside"), output_lock(tmp_path / "a", "test"):
        raise RuntimeError("inside")
    assert not (tmp_path / "a").exists()  # created here, nothing but the lock: removed again
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path / "b")], stdout=subprocess.PIPE
    )
    try:
        assert holder.stdout.readline() == b"locked\n"
        with pytest.raises(OutputLockedError, match=f"process {holder.pid}"):
            with output_lock(tmp_path / "b", "test"):
                pass
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    finally:
        holder.kill()
        holder.wait()
    assert (tmp_path / "b" / LOCK_FILENAME).exists()  # left behind by kill -9 ...
    with output_lock(tmp_path / "b", "test") as folder:  # ... and no obstacle
        assert folder == tmp_path / "b"
