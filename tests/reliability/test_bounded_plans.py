"""Huge requested counts: a clear error or a lazy plan, never memory that grows with the count."""

import time
import tracemalloc

import pytest

import pcsg_bench.expert.recorder as recorder
from pcsg_bench.core.bounds import MAX_EPISODES
from pcsg_bench.expert.recorder import CollectConfig, collect, iter_episode_plans
from pcsg_bench.leaderboard.evaluator import MAX_EVAL_SEEDS, EvalConfig

SMALL_BYTES = 20 * 2**20  # far below what 10^8 planned runs (or 10^6 episodes) would need


class _FirstStep(Exception):
    pass


def test_huge_seed_counts_are_refused_at_once():
    start = time.monotonic()
    with pytest.raises(ValueError, match=f"at most {MAX_EVAL_SEEDS}"):
        EvalConfig(routes="smoke", agent="expert", out="unused", seeds=100_000_000)
    assert time.monotonic() - start < 1.0


def test_a_huge_collection_plans_lazily(tmp_path, monkeypatch):
    seen = []

    def first_chunk(self, todo):
        seen.append([p.index for p in todo])
        raise _FirstStep

    monkeypatch.setattr(recorder._Recorder, "record", first_chunk)
    # The largest collection accepted (pcsg_bench.core.bounds; beyond it: a one-line error).
    cfg = CollectConfig(out=str(tmp_path / "ds"), suite="smoke", episodes=MAX_EPISODES)
    tracemalloc.start()
    try:
        start = time.monotonic()
        with pytest.raises(_FirstStep):
            collect(cfg, progress=False)
        elapsed = time.monotonic() - start
        _now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert seen == [list(range(recorder.PLAN_CHUNK_PER_WORKER))]
    assert peak < SMALL_BYTES and elapsed < 10.0
    plans = iter_episode_plans(cfg, start=MAX_EPISODES - 1)
    assert next(plans).episode_id.startswith("e999999-")
