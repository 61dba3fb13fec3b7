"""Each DDP rank's share of the global batches: the distributed sampler of training.

:class:`ShardedBatchSampler` cuts a frame order (one epoch of
:class:`~pcsg_bench.agents.training.EpisodePoolSampler`, or the validation frames in order) into
the global batches of ``batch_size`` frames a single process would take, and gives rank ``r`` of
``N`` the ``r``-th of ``N`` contiguous, disjoint slices of each (``batch_size / N`` frames). So the
ranks of one step together process exactly the single-process batch of that step, whatever
``N``: the order comes from ``(seed, epoch)`` alone, and each episode pool is still read within a
few consecutive steps (each rank decodes only the episodes of its slices).

A short last batch of ``L`` frames is split as evenly as possible (the first ``L mod N`` ranks take
one frame more); :meth:`ShardedBatchSampler.share_weight` is the factor that makes the mean of the
ranks' losses the loss of the whole batch. In ``lockstep`` (training: DDP's collectives need every
rank to take every step) a last batch with fewer frames than ranks is dropped: at most ``N - 1``
frames per epoch, none with one process.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sized

import numpy as np
from torch.utils.data import Sampler

__all__ = ["ShardedBatchSampler"]


class ShardedBatchSampler(Sampler[list[int]]):
    """Rank ``rank``'s slice of every global batch of ``sampler``'s order.

    Args:
        sampler: The frame order of an epoch (iterable, sized; its ``set_epoch`` is called by
            :meth:`set_epoch` when it has one).
        batch_size: Frames of a global batch, over all ranks [-].
        rank: This rank [-].
        world_size: Ranks [-].
        lockstep: Every rank yields a share of every batch (a last batch with fewer frames than
            ranks is dropped); else ranks without a frame in a batch skip it.

    Raises:
        ValueError: A batch size or rank out of range.
    """

    def __init__(
        self,
        sampler: Iterable[int],
        batch_size: int,
        rank: int = 0,
        world_size: int = 1,
        lockstep: bool = True,
    ) -> None:
        if batch_size < 1 or world_size < 1 or not 0 <= rank < world_size:
            raise ValueError(
                f"need batch_size >= 1 and 0 <= rank < world_size, got batch_size "
                f"{batch_size}, rank {rank}, world_size {world_size}"
            )
        self.sampler = sampler
        self.batch_size = int(batch_size)
        self.rank = int(rank)
        self.world_size = int(world_size)
        self.lockstep = bool(lockstep)

    def set_epoch(self, epoch: int) -> None:
        """Select the epoch of the underlying order."""
        if hasattr(self.sampler, "set_epoch"):
            self.sampler.set_epoch(epoch)

    def global_batch_sizes(self) -> list[int]:
        """Frames of each global batch this sampler's rank takes a share of, in step order."""
        n = len(self.sampler) if isinstance(self.sampler, Sized) else len(list(self.sampler))
        full, last = divmod(n, self.batch_size)
        sizes = [self.batch_size] * full + ([last] if last else [])
        if self.lockstep:
            return [s for s in sizes if s >= self.world_size]
        return [s for s in sizes if self._share_size(s) > 0]

    def share_weight(self, global_size: int, local_size: int) -> float:
        """The factor of a rank's mean loss that makes the ranks' average the batch mean.

        DDP averages the ranks' gradients; with ``local_size`` of ``global_size`` frames the
        rank's share of the batch mean is ``local_size / global_size``, i.e. its mean loss times
        ``local_size * world_size / global_size`` (exactly 1.0 for equal shares).
        """
        return local_size * self.world_size / global_size

    def _share_size(self, global_size: int) -> int:
        base, extra = divmod(global_size, self.world_size)
        return base + (1 if self.rank < extra else 0)

    def __len__(self) -> int:
        return len(self.global_batch_sizes())

    def __iter__(self) -> Iterator[list[int]]:
        order = np.fromiter(self.sampler, dtype=np.int64)
        for start in range(0, len(order), self.batch_size):
            batch = order[start : start + self.batch_size]
            if self.lockstep and len(batch) < self.world_size:
                return  # only the last batch can be this short
            share = np.array_split(batch, self.world_size)[self.rank]
            if len(share):
                yield share.tolist()
