"""CPUSyncBatchNorm: over 2 gloo ranks it computes BatchNorm of the whole batch, gradients too."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from pcsg_bench.agents.ddp_launch import launch_local
from pcsg_bench.agents.distributed import process_group, rank_env
from pcsg_bench.agents.sync_batch_norm import CPUSyncBatchNorm, convert_sync_batch_norm

#: Frames of each rank: unequal, as in the short last batch of an epoch.
SHARES = (3, 2)


def _net_and_batch() -> tuple[nn.Module, torch.Tensor, torch.Tensor]:
    """A float64 conv net with 2D and 1D batch norms, a batch and its targets."""
    torch.manual_seed(0)
    net = nn.Sequential(
        nn.Conv2d(3, 6, 3),
        nn.BatchNorm2d(6),
        nn.ReLU(),
        nn.Flatten(),
        nn.Linear(6 * 4 * 4, 5),
        nn.BatchNorm1d(5),
        nn.Linear(5, 2),
    ).double()
    gen = torch.Generator().manual_seed(1)
    x = torch.randn(sum(SHARES), 3, 6, 6, generator=gen, dtype=torch.float64) * 3 + 1
    y = torch.randn(sum(SHARES), 2, generator=gen, dtype=torch.float64)
    return net, x, y


def _loss(out: torch.Tensor, y: torch.Tensor, n_global: int) -> torch.Tensor:
    """This rank's part of the global batch's mean loss (the parts sum to it)."""
    return ((out - y) ** 2).sum() / n_global


def _rank_run(result: str) -> None:
    """One rank: its share through the converted net; rank 0 saves what every rank computed."""
    with process_group(rank_env(), "cpu") as ranks:
        net, x, y = _net_and_batch()
        net = convert_sync_batch_norm(net, ranks.device, ranks.norm_group)
        start = sum(SHARES[: ranks.rank])
        rows = slice(start, start + SHARES[ranks.rank])
        out = net(x[rows])
        _loss(out, y[rows], len(x)).backward()
        mine = {
            "out": out.detach(),
            "grads": {k: p.grad for k, p in net.named_parameters()},
            "state": net.state_dict(),
        }
        every = ranks.gather(mine)
        if ranks.is_main:
            torch.save(every, result)


def test_two_ranks_compute_the_batch_norm_of_the_whole_batch(tmp_path: Path) -> None:
    net, x, y = _net_and_batch()
    out = net(x)
    _loss(out, y, len(x)).backward()
    launch_local(_rank_run, 2, (str(tmp_path / "ranks.pt"),))
    ranks = torch.load(tmp_path / "ranks.pt", weights_only=True)
    tol = {"rtol": 1e-10, "atol": 1e-12}  # float64: only the order of the sums differs
    torch.testing.assert_close(torch.cat([r["out"] for r in ranks]), out.detach(), **tol)
    for name, p in net.named_parameters():
        # Each rank's gradient is its share of the sum of the ranks' losses: DDP adds them.
        torch.testing.assert_close(sum(r["grads"][name] for r in ranks), p.grad, **tol)
    for key, value in net.state_dict().items():  # running statistics: the global batch's
        for r in ranks:
            torch.testing.assert_close(r["state"][key], value, **tol)


def test_conversion_keeps_the_tensors_and_eval_is_plain_batch_norm() -> None:
    net, x, _ = _net_and_batch()
    net.eval()
    before = net(x)
    keys = list(net.state_dict())
    weight = net[1].weight
    synced = convert_sync_batch_norm(net, torch.device("cpu"))
    assert isinstance(synced[1], CPUSyncBatchNorm) and isinstance(synced[5], CPUSyncBatchNorm)
    assert synced[1].weight is weight and not synced[1].training
    assert list(synced.state_dict()) == keys  # checkpoints load into the plain model
    torch.testing.assert_close(synced(x), before)
    # Outside a process group (one process) training mode is BatchNorm as well.
    plain, x, _ = _net_and_batch()
    torch.testing.assert_close(
        convert_sync_batch_norm(_net_and_batch()[0], torch.device("cpu"))(x), plain(x)
    )
