"""Turning and moving-off frames: which frames they are, their loss weight, and the split L1 of
``metrics.jsonl``."""

from __future__ import annotations

import pytest
import torch

from pcsg_bench.agents.pcsg.loss import waypoint_l1_loss
from pcsg_bench.agents.turn_frames import (
    StandingDecisions,
    TurnL1,
    moving_off,
    turning,
    waypoint_weights,
)


def _frames(last_y: list[float]) -> torch.Tensor:
    """(B, 4, 2) waypoints 2 m apart ahead whose lateral offset grows to ``last_y`` at +2 s."""
    x = torch.tensor([2.0, 4.0, 6.0, 8.0])
    return torch.stack([torch.stack([x, torch.linspace(0.25, 1.0, 4) * y], dim=1) for y in last_y])


def test_a_frame_turns_when_its_last_waypoint_lies_beyond_the_threshold() -> None:
    wp = _frames([0.0, 1.4, -1.6, 2.5, -0.3])
    assert turning(wp, 1.5).tolist() == [False, False, True, True, False]
    q = waypoint_weights(wp, 1.5, 4.0)  # 1, 1, 4, 4, 1 scaled to mean 1
    assert q.tolist() == pytest.approx([x * 5 / 11 for x in (1.0, 1.0, 4.0, 4.0, 1.0)])
    # Under DDP the scale is the global batch's: here a second rank's 5 straight frames.
    global_q = waypoint_weights(wp, 1.5, 4.0, total=lambda t: t + torch.tensor([5.0, 5.0]))
    assert global_q.tolist() == pytest.approx([x * 10 / 16 for x in (1.0, 1.0, 4.0, 4.0, 1.0)])


def test_the_weighted_loss_moves_the_l1_optimum_onto_the_rare_turns() -> None:
    # Nine straight frames and one turn; a model that can only predict one trajectory for all.
    labels = _frames([0.0] * 9 + [3.0])
    weights = waypoint_weights(labels, 1.5, 10.0)

    def loss(y: float, w: torch.Tensor | None) -> float:
        pred = _frames([y]).expand_as(labels)
        return float(waypoint_l1_loss(pred, labels, "mean", w))

    assert loss(0.0, None) < loss(3.0, None)  # the plain mean keeps the straight answer
    assert loss(3.0, weights) < loss(0.0, weights)  # weighted, the turn wins
    # Weights of one change nothing; the weighted mean of equal errors is that error.
    assert loss(1.0, torch.ones(10)) == pytest.approx(loss(1.0, None))
    with pytest.raises(ValueError, match="weights"):
        waypoint_l1_loss(labels, labels, "mean", torch.ones(3))


def _straight(steps: list[float]) -> torch.Tensor:
    """(B, 4, 2) straight-ahead waypoints whose k-th lies at (k + 1) · step metres."""
    k = torch.arange(1, 5, dtype=torch.float32)
    return torch.stack([torch.stack([k * s, torch.zeros(4)], dim=1) for s in steps])


def test_a_frame_moves_off_when_the_ego_stands_and_its_label_makes_the_controller_go() -> None:
    # Steps of 0.25 m per 0.5 s: desired speed 0.5 m/s >= the 0.4 m/s brake threshold (go);
    # 0.1 m: 0.2 m/s (the controller brakes). Standing: speed < 0.1 m/s.
    wp = _straight([0.25, 0.25, 0.1, 0.0, 0.25])
    speed = torch.tensor([0.0, 3.0, 0.0, 0.05, 0.09])
    assert moving_off(wp, speed).tolist() == [True, False, False, False, True]
    q = waypoint_weights(wp, 1.5, 3.0, speed=speed, start_weight=4.0)  # 4, 1, 1, 1, 4
    assert q.tolist() == pytest.approx([x * 5 / 11 for x in (4.0, 1.0, 1.0, 1.0, 4.0)])
    # A frame that turns and moves off weighs the product.
    turn = _frames([3.0])
    turn[:, :, 0] = torch.tensor([0.25, 0.5, 0.75, 1.0])
    both = torch.cat([turn, _straight([0.0])])
    q = waypoint_weights(both, 1.5, 3.0, speed=torch.zeros(2), start_weight=2.0)
    assert q.tolist() == pytest.approx([6.0 * 2 / 7, 1.0 * 2 / 7])
    with pytest.raises(ValueError, match="speed"):
        waypoint_weights(wp, 1.5, 3.0, start_weight=2.0)


def test_the_start_weight_moves_a_standing_frames_l1_optimum_to_go() -> None:
    # Two standing frames that stay for each that goes (the expert data's share): a model with
    # one answer for all predicts "stay" (the median) unless the moving-off frames weigh more.
    labels = _straight([0.0, 0.0, 0.5])
    speed = torch.zeros(3)

    def loss(step: float, start_weight: float) -> float:
        w = waypoint_weights(labels, 1.5, 1.0, speed=speed, start_weight=start_weight)
        return float(waypoint_l1_loss(_straight([step]).expand_as(labels), labels, "mean", w))

    assert loss(0.0, 1.0) < loss(0.5, 1.0)
    assert loss(0.5, 3.0) < loss(0.0, 3.0)


def test_turn_l1_known_sums_and_merge() -> None:
    labels = _frames([0.0, 2.0, -3.0])
    pred = labels.clone()
    pred[0] += 0.5  # straight frame: every coordinate 0.5 m off
    pred[1] += 1.0  # turning frames: 1 m and 0 m off
    a = TurnL1(1.5)
    a.add(pred, labels)
    assert a.metrics("val") == {
        "val_waypoint_l1_turn": pytest.approx(0.5),
        "val_waypoint_l1_straight": pytest.approx(0.5),
        "val_turn_frames": 2,
    }
    b = TurnL1(1.5)
    b.add(labels[:1], labels[:1])  # one straight frame without error
    merged = TurnL1.merged([a, b]).metrics("train")
    assert merged["train_waypoint_l1_straight"] == pytest.approx(0.25)
    assert TurnL1(1.5).metrics("val")["val_waypoint_l1_turn"] is None


def test_standing_decisions_known_counts_and_merge() -> None:
    # Labels: standing go, standing go, standing stay, moving (not counted).
    labels = _straight([0.5, 0.5, 0.0, 2.0])
    speed = torch.tensor([0.0, 0.0, 0.0, 5.0])
    pred = _straight([0.5, 0.1, 0.3, 0.0])  # go (hit), stay (miss), go (miss), -
    a = StandingDecisions()
    a.add(pred, labels, speed)
    assert (a.go_n, a.go_hit, a.stay_n, a.stay_hit) == (2, 1, 1, 0)
    assert a.metrics("val") == {
        "val_start_recall": 0.5,
        "val_stay_recall": 0.0,
        "val_start_frames": 2,
    }
    b = StandingDecisions()
    b.add(labels[2:3], labels[2:3], speed[2:3])  # a standing stay predicted right
    merged = StandingDecisions.merged([a, b]).metrics("val")
    assert merged["val_stay_recall"] == 0.5 and merged["val_start_recall"] == 0.5
    assert StandingDecisions().metrics("val")["val_start_recall"] is None
