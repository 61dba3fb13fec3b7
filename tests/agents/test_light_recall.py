"""The light head's per-state recall: known answers."""

from __future__ import annotations

import torch

from pcsg_bench.agents.light_recall import LightRecall

RED, YELLOW, GREEN, NONE = 0, 1, 2, 3


def _logits(states: list[int]) -> torch.Tensor:
    return torch.nn.functional.one_hot(torch.tensor(states), 4).float()


def test_recall_per_state_and_accuracy() -> None:
    r = LightRecall()
    # 2 red (1 right), 2 green (both called red), 4 none (all right).
    r.add(
        _logits([RED, GREEN, RED, RED, NONE, NONE, NONE, NONE]),
        torch.tensor([RED, RED, GREEN, GREEN, NONE, NONE, NONE, NONE]),
    )
    assert r.metrics("val") == {"val_light_red_recall": 0.5, "val_light_green_recall": 0.0}
    assert r.accuracy() == 5 / 8  # high although green is never recognised


def test_merged_ranks_equal_one_pass_and_absent_states_are_none() -> None:
    labels = torch.tensor([RED, NONE, RED, NONE])
    logits = _logits([RED, NONE, NONE, NONE])
    one = LightRecall()
    one.add(logits, labels)
    a, b = LightRecall(), LightRecall()
    a.add(logits[:2], labels[:2])
    b.add(logits[2:], labels[2:])
    merged = LightRecall.merged([a, b])
    assert torch.equal(merged.frames, one.frames) and torch.equal(merged.hits, one.hits)
    assert one.metrics("val") == {"val_light_red_recall": 0.5, "val_light_green_recall": None}
    assert LightRecall().accuracy() is None
