"""ShardedBatchSampler: the ranks of a step together take exactly the single-process batch."""

from __future__ import annotations

import pytest

from pcsg_bench.agents.sharded_batches import ShardedBatchSampler
from pcsg_bench.agents.training import EpisodePoolSampler


def _order(epoch: int) -> EpisodePoolSampler:
    s = EpisodePoolSampler([range(0, 7), range(7, 12), range(12, 19)], pool_episodes=2, seed=5)
    s.set_epoch(epoch)
    return s


@pytest.mark.parametrize("world", [1, 2, 3, 4])
def test_rank_shares_make_up_the_single_process_batches(world: int) -> None:
    single = list(ShardedBatchSampler(_order(2), batch_size=4))
    assert [len(b) for b in single] == [4, 4, 4, 4, 3]  # 19 frames: a short last batch
    assert [i for b in single for i in b] == list(_order(2))
    shards = [ShardedBatchSampler(_order(2), 4, rank, world) for rank in range(world)]
    steps = [list(s) for s in shards]
    assert len({len(s) for s in steps}) == 1  # lockstep: the same step count on every rank
    for step, batch in enumerate(single):
        if len(batch) < world:
            assert step == len(single) - 1 and len(steps[0]) == step  # dropped, last only
            continue
        assert [i for s in steps for i in s[step]] == batch  # disjoint, contiguous, in order
        sizes = shards[0].global_batch_sizes()
        weights = [shards[r].share_weight(sizes[step], len(steps[r][step])) for r in range(world)]
        # The ranks' weighted mean losses average to the batch mean: Σ w_r n_r / (N n) = 1/n.
        assert sum(weights) == pytest.approx(world)
        assert all(w == 1.0 for w in weights) or len(batch) % world
    assert all(len(s) == len(shards[0]) == len(shards[0].global_batch_sizes()) for s in steps)


def test_epochs_reorder_and_validation_skips_empty_shares() -> None:
    batches = ShardedBatchSampler(_order(0), 4, rank=1, world_size=2)
    batches.set_epoch(1)
    first = list(batches)
    batches.set_epoch(2)
    assert list(batches) != first
    # Not in lockstep (validation): a rank without a frame of the last batch skips it.
    frames = list(range(5))
    assert list(ShardedBatchSampler(frames, 4, 0, 3, lockstep=False)) == [[0, 1], [4]]
    assert list(ShardedBatchSampler(frames, 4, 2, 3, lockstep=False)) == [[3]]
    assert len(ShardedBatchSampler(frames, 4, 2, 3, lockstep=False)) == 1
    assert list(ShardedBatchSampler(frames, 4, 2, 3)) == [[3]]  # the last batch (1 < 3) dropped
    with pytest.raises(ValueError, match="rank < world_size"):
        ShardedBatchSampler(frames, 4, 3, 3)
