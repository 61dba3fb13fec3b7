"""The creeping rule: when it creeps, for how long, what stops it, and how it steers."""

from __future__ import annotations

import numpy as np
import pytest

from pcsg_bench.agents.controller import WaypointController
from pcsg_bench.agents.creep import CreepConfig, CreepRule

PPM = 4.0  # the small preset's lidar_bev: 128 × 128 cells, 32 m ahead × ±16 m


def empty_bev() -> np.ndarray:
    return np.zeros((2, 128, 128), dtype=np.float32)


def bev_with_point(x: float, y: float, channel: int = 1) -> np.ndarray:
    """A BEV with one cell set at (x ahead of the rear axle, y left) [m]."""
    bev = empty_bev()
    bev[channel, int(np.floor((32 - x) * PPM)), int(np.floor((16 - y) * PPM))] = 0.2
    return bev


def drive(rule: CreepRule, speeds, bevs) -> list[float | None]:
    return [rule.step(v, b) for v, b in zip(speeds, bevs, strict=True)]


def test_it_creeps_after_standing_s_for_duration_s_then_waits_again() -> None:
    rule = CreepRule(CreepConfig(standing_s=1.0, duration_s=0.5, speed=2.0), PPM)
    out = drive(rule, [0.0] * 25, [empty_bev()] * 25)
    # 10 steps of 0.1 s standing: the 10th step starts a 5-step creep, then 10 more to stand.
    assert out[:9] == [None] * 9
    assert out[9:14] == [2.0] * 5
    assert out[14:23] == [None] * 9
    assert out[23] == 2.0
    assert rule.creeps == 2


def test_moving_restarts_the_standing_count_and_reset_forgets_it() -> None:
    rule = CreepRule(CreepConfig(standing_s=1.0), PPM)
    speeds = [0.0] * 9 + [0.5] + [0.0] * 9
    assert drive(rule, speeds, [empty_bev()] * len(speeds)) == [None] * len(speeds)
    assert rule.step(0.0, empty_bev()) == rule.config.speed  # the 10th standing step in a row
    rule.reset()
    assert (rule.standing_steps, rule.creep_steps_left, rule.creeps) == (0, 0, 0)


@pytest.mark.parametrize(
    ("x", "y", "channel", "clear"),
    [
        (5.0, 0.0, 1, False),  # an obstacle 5 m ahead, on the ego's axis
        (7.9, 1.4, 1, False),  # the box's far left corner
        (5.0, 0.0, 0, True),  # ground returns (channel 0) never block
        (8.5, 0.0, 1, True),  # beyond the clear length
        (5.0, -2.0, 1, True),  # beside the box, in the right neighbour lane
    ],
)
def test_the_clear_box(x: float, y: float, channel: int, clear: bool) -> None:
    rule = CreepRule(CreepConfig(), PPM)
    assert rule.clear_ahead(bev_with_point(x, y, channel)) is clear


def test_something_ahead_holds_it_and_stops_a_creep_under_way() -> None:
    rule = CreepRule(CreepConfig(standing_s=1.0, duration_s=1.0), PPM)
    blocked = bev_with_point(4.0, 0.0)
    assert drive(rule, [0.0] * 30, [blocked] * 30) == [None] * 30  # stands against it
    assert rule.step(0.0, empty_bev()) == rule.config.speed  # it leaves: creep at once
    assert rule.step(0.3, empty_bev()) == rule.config.speed
    assert rule.step(0.5, blocked) is None  # it comes back: the creep ends
    assert rule.creep_steps_left == 0


def test_a_bunched_path_is_replaced_by_a_straight_one() -> None:
    rule = CreepRule(CreepConfig(min_path=1.0), PPM)
    bunched = np.array([[0.01, 0.02], [0.02, 0.03], [0.02, 0.05], [0.03, 0.06]])
    straight = rule.path(bunched)
    np.testing.assert_array_equal(straight, [[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    curve = np.array([[1.0, 0.1], [2.0, 0.4], [2.9, 0.9], [3.7, 1.6]])
    np.testing.assert_array_equal(rule.path(curve), curve)
    # Through the controller: straight ahead at the creep speed from standing.
    action = WaypointController().control(straight, 0.0, min_speed=2.0)
    assert action[0] == 0.0 and action[1] > 0.0 and action[2] == 0.0


def test_the_controller_floor() -> None:
    stand = np.zeros((4, 2))
    assert WaypointController().control(stand, 0.0)[2] == 1.0  # v̂ = 0: brake
    ctrl = WaypointController()
    action = ctrl.control(stand, 0.0, min_speed=2.0)
    assert action[1] > 0.0 and action[2] == 0.0 and ctrl.last["desired_speed"] == 2.0
    # The safety cap still wins over the floor.
    assert WaypointController().control(stand, 0.0, target_speed=0.0, min_speed=2.0)[2] == 1.0
    with pytest.raises(ValueError, match="min_speed must be finite"):
        WaypointController().control(stand, 0.0, min_speed=float("nan"))


def test_bad_configs_and_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match=r"CreepConfig.standing_s must be finite and > 0"):
        CreepConfig(standing_s=0.0)
    with pytest.raises(ValueError, match="px_per_m"):
        CreepRule(CreepConfig(), 0.0)
    with pytest.raises(ValueError, match=r"lidar_bev must have shape \(2, Hb, Wb\)"):
        CreepRule().clear_ahead(np.zeros((128, 128)))
