"""launch_local: a torchrun-like local world; a failing rank fails the run with its own error."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import torch.distributed as dist

from pcsg_bench.agents.ddp_launch import launch_local
from pcsg_bench.agents.distributed import RANK_ENV, process_group, rank_env


def _report_env(folder: str) -> None:
    env = rank_env()
    with process_group(env, "cpu") as ranks:
        assert dist.get_backend() == "gloo" and ranks.world_size == 2
        values = ranks.gather(ranks.rank * 10)
        Path(folder, f"rank{ranks.rank}").write_text(
            f"{env.rank} {env.world_size} {env.local_rank} {values} {ranks.from_main(ranks.rank)}"
        )


def _rank1_fails() -> None:
    with process_group(rank_env(), "cpu") as ranks:
        if ranks.rank == 1:
            raise ValueError("rank 1 found a bad episode")
        dist.barrier()  # rank 0 would wait here forever if the failure were not propagated


def test_ranks_get_torchrun_environment(tmp_path: Path) -> None:
    launch_local(_report_env, 2, (str(tmp_path),))
    assert (tmp_path / "rank0").read_text() == "0 2 0 [0, 10] 0"
    assert (tmp_path / "rank1").read_text() == "1 2 1 [0, 10] 0"
    assert not any(k in os.environ for k in RANK_ENV)  # the launching process is unchanged


def test_a_failing_rank_fails_the_run_with_its_error() -> None:
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="rank 1 found a bad episode"):
        launch_local(_rank1_fails, 2)
    assert time.monotonic() - t0 < 60  # no hang in rank 0's barrier
    with pytest.raises(ValueError, match="integer >= 1"):
        launch_local(_rank1_fails, 0)
