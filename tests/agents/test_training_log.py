"""TensorBoard logs of `train`: every finite number of an epoch record, read back exactly."""

from __future__ import annotations

import math

import pytest

from pcsg_bench.agents.training_log import TENSORBOARD_DIR, TensorBoardLog, scalar_tags


def test_tags_group_train_and_val_and_skip_what_is_not_a_curve():
    record = {
        "epoch": 3,
        "is_best": True,
        "lr": 1e-4,
        "train_loss": 0.5,
        "val_waypoint_l1": 0.25,
        "val_loss": None,
        "train_light_acc": math.nan,
        "split": "towns",
        "val_terms": {"seg_front": 0.75, "align": None},
    }
    assert scalar_tags(record) == {
        "epoch/lr": 1e-4,
        "train/loss": 0.5,
        "val/waypoint_l1": 0.25,
        "val/terms/seg_front": 0.75,
    }


def test_event_files_read_back_with_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    with TensorBoardLog(tmp_path) as tb:
        tb.add({"epoch": 1, "train_loss": 2.0, "lr": 0.1})
        tb.add({"epoch": 2, "train_loss": 1.5, "lr": 0.1})
    events = EventAccumulator(str(tmp_path / TENSORBOARD_DIR))
    events.Reload()
    losses = [(e.step, e.value) for e in events.Scalars("train/loss")]
    assert losses == [(1, 2.0), (2, pytest.approx(1.5))]
    assert [e.step for e in events.Scalars("epoch/lr")] == [1, 2]
