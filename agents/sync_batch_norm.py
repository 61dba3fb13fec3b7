"""Batch normalisation over the global batch of a DDP run, on the CPU (gloo) as on a GPU.

Under DDP every rank sees only its share of a batch, so a plain ``BatchNorm`` layer would
normalise with the statistics of ``batch_size / world_size`` frames and the run would no longer
compute what a single process computes on the whole batch. ``torch.nn.SyncBatchNorm`` fixes that
on GPUs only: in torch 2.13, DDP refuses it for CPU modules ("SyncBatchNorm layers only work with
GPU modules") and its kernels (``batch_norm_stats``) have no CPU implementation.

:class:`CPUSyncBatchNorm` is the same computation in plain tensor operations around one
differentiable all-reduce (:class:`_SumOverRanks`, what torch's deprecated
``torch.distributed.nn.functional.all_reduce`` does) of each rank's frame count and sums of x and
x², taken in float64 from its own (Welford) mean and variance, so the global variance
``E[x²] - E[x]²`` loses nothing to cancellation. The backward of each all-reduce sums the gradients of every rank, so every
rank's input gradient is that of the sum of all ranks' losses, which DDP then averages: the
gradients are those of the single-process layer on the global batch. The running statistics are
updated from the global statistics (unbiased variance, as ``BatchNorm``), so they are identical
on every rank and equal the single-process ones. In eval mode it is a plain ``BatchNorm``.

:func:`convert_sync_batch_norm` swaps a model's batch-norm layers for torch's ``SyncBatchNorm``
on CUDA and for :class:`CPUSyncBatchNorm` on the CPU; the state_dict keys do not change, so the
checkpoints load into the plain model.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.distributed as dist
from torch import nn

__all__ = ["CPUSyncBatchNorm", "convert_sync_batch_norm"]


class _SumOverRanks(torch.autograd.Function):
    """``all_reduce(SUM)`` with a gradient: y = Σ_ranks x, so dx = Σ_ranks dy."""

    @staticmethod
    def forward(ctx: Any, tensor: torch.Tensor, group: dist.ProcessGroup | None) -> torch.Tensor:
        ctx.group = group
        total = tensor.clone(memory_format=torch.contiguous_format)
        dist.all_reduce(total, group=group)
        return total

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        return _SumOverRanks.apply(grad, ctx.group), None


def _sum_over_ranks(tensor: torch.Tensor, group: dist.ProcessGroup | None) -> torch.Tensor:
    """The sum of ``tensor`` over the ranks of ``group``, differentiable."""
    return _SumOverRanks.apply(tensor, group)


class CPUSyncBatchNorm(nn.modules.batchnorm._BatchNorm):
    """``BatchNorm`` whose training statistics are those of the batch of all ranks.

    Args:
        num_features: Channels (dimension 1 of the input).
        eps: Added to the variance [-].
        momentum: Running-statistics update factor [-]; None = cumulative average.
        affine: Learn a per-channel scale and shift [bool].
        track_running_stats: Keep running statistics for eval mode [bool].
        group: The process group to reduce over; None = the default group. A group of its own
            keeps these collectives apart from DDP's gradient buckets.
    """

    def __init__(
        self,
        num_features: int,
        eps: float = 1e-5,
        momentum: float | None = 0.1,
        affine: bool = True,
        track_running_stats: bool = True,
        group: dist.ProcessGroup | None = None,
    ) -> None:
        super().__init__(num_features, eps, momentum, affine, track_running_stats)
        self.group = group

    def _check_input_dim(self, input: torch.Tensor) -> None:
        if input.dim() < 2:
            raise ValueError(f"expected at least 2D input (got {input.dim()}D input)")

    def forward(self, input: torch.Tensor) -> torch.Tensor:
        """Normalise ``input`` (N, C, ...) with the global statistics in training mode."""
        self._check_input_dim(input)
        synced = self.training and dist.is_initialized() and dist.get_world_size(self.group) > 1
        if not synced:
            return super().forward(input)
        dims = [0, *range(2, input.dim())]
        shape = (1, -1) + (1,) * (input.dim() - 2)
        # This rank's mean and variance (precise, Welford), as sums of x and x² in float64 (no
        # cancellation in E[x²] - E[x]² at that precision), added over the ranks: one collective
        # in the forward pass and, by its gradient, one in the backward pass.
        var_r, mean_r = (t.double() for t in torch.var_mean(input, dims, correction=0))
        local_n = input.numel() // input.shape[1]
        sums = torch.cat([mean_r, var_r + mean_r * mean_r, mean_r.new_ones(1)]) * local_n
        sums = _sum_over_ranks(sums, self.group)
        c, n = input.shape[1], sums[-1].detach()
        mean64 = sums[:c] / n
        var64 = (sums[c : 2 * c] / n - mean64 * mean64).clamp(min=0.0)
        mean, var = mean64.to(input.dtype), var64.to(input.dtype)
        # x * scale + shift in one pass, as torch's CPU kernel applies it.
        scale = torch.rsqrt(var + self.eps)
        if self.affine:
            scale = scale * self.weight
        shift = -mean * scale + (self.bias if self.affine else 0.0)
        out = torch.addcmul(shift.view(shape), input, scale.view(shape))
        if self.track_running_stats:
            unbiased = var.detach() * (n / (n - 1).clamp(min=1)).to(var.dtype)
            self._update_running_stats(mean.detach(), unbiased)
        return out

    @torch.no_grad()
    def _update_running_stats(self, mean: torch.Tensor, unbiased_var: torch.Tensor) -> None:
        """``BatchNorm``'s update: an exponential (or, with momentum None, cumulative) average."""
        self.num_batches_tracked.add_(1)
        factor = 1.0 / float(self.num_batches_tracked) if self.momentum is None else self.momentum
        self.running_mean.lerp_(mean, factor)
        self.running_var.lerp_(unbiased_var, factor)


def convert_sync_batch_norm(
    module: nn.Module, device: torch.device, group: dist.ProcessGroup | None = None
) -> nn.Module:
    """``module`` with every batch-norm layer synchronised over the ranks (same state_dict).

    Args:
        module: The model (its BatchNorm1d/2d/3d layers are replaced, their state copied).
        device: Where the model runs: CUDA gets ``torch.nn.SyncBatchNorm``, the CPU
            :class:`CPUSyncBatchNorm`.
        group: The process group of the reductions; None = the default group.
    """
    if device.type == "cuda":
        return nn.SyncBatchNorm.convert_sync_batchnorm(module, process_group=group)
    if isinstance(module, nn.modules.batchnorm._BatchNorm) and not isinstance(
        module, CPUSyncBatchNorm
    ):
        synced = CPUSyncBatchNorm(
            module.num_features,
            module.eps,
            module.momentum,
            module.affine,
            module.track_running_stats,
            group,
        )
        # The layer's own tensors (as torch's converter does): dtype, device and
        # requires_grad stay, and an optimizer already holding the parameters keeps them.
        if module.affine:
            synced.weight, synced.bias = module.weight, module.bias
        if module.track_running_stats:
            synced.running_mean, synced.running_var = module.running_mean, module.running_var
            synced.num_batches_tracked = module.num_batches_tracked
        synced.train(module.training)
        return synced
    for name, child in module.named_children():
        module.add_module(name, convert_sync_batch_norm(child, device, group))
    return module
