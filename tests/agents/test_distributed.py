"""The ranks of a run from torchrun's environment; the device check."""

from __future__ import annotations

import pytest
import torch

from pcsg_bench.agents.distributed import RankEnv, Ranks, process_group, rank_env, resolve_device

TORCHRUN = {
    "RANK": "1",
    "WORLD_SIZE": "2",
    "LOCAL_RANK": "1",
    "MASTER_ADDR": "h",
    "MASTER_PORT": "1",
}


def test_rank_env_reads_torchrun_variables() -> None:
    assert rank_env({}) is None
    assert rank_env(TORCHRUN) == RankEnv(rank=1, world_size=2, local_rank=1)
    with pytest.raises(ValueError, match="MASTER_PORT"):
        rank_env({k: v for k, v in TORCHRUN.items() if k != "MASTER_PORT"})
    with pytest.raises(ValueError, match="integers"):
        rank_env({**TORCHRUN, "RANK": "one"})
    with pytest.raises(ValueError, match="inconsistent"):
        rank_env({**TORCHRUN, "RANK": "2"})


def test_one_process_opens_no_group_and_cuda_is_checked() -> None:
    with process_group(None, "cpu") as ranks:
        assert ranks == Ranks() and ranks.is_main and not ranks.distributed
        assert ranks.gather(3) == [3] and ranks.from_main("x") == "x"
    with process_group(RankEnv(0, 1, 0), "cpu") as ranks:
        assert not torch.distributed.is_initialized() and ranks.world_size == 1
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA is not available"):
            resolve_device("cuda")
    with pytest.raises(ValueError, match="'cpu' or 'cuda'"):
        resolve_device("tpu")
