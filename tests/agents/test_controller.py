"""TransFuser PID controller: PID facts, steering sign, speed/brake logic, action bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcsg_bench.agents.controller import ControllerConfig, PIDController, WaypointController


def test_pid_known_answers_window_mean_and_derivative() -> None:
    pid = PIDController(1.25, 0.75, 0.3, n=40)
    # Window pre-filled with 40 zeros: integral = 0.4 / 40, derivative = 0.4 − 0.
    assert pid.step(0.4) == pytest.approx(1.25 * 0.4 + 0.75 * 0.01 + 0.3 * 0.4)
    assert pid.step(0.2) == pytest.approx(1.25 * 0.2 + 0.75 * (0.6 / 40) + 0.3 * (0.2 - 0.4))
    assert pid.integral == pytest.approx(0.6 / 40)
    assert pid.derivative == pytest.approx(-0.2)


def test_pid_window_forgets_old_errors() -> None:
    pid = PIDController(0.0, 1.0, 0.0, n=3)
    outs = [pid.step(e) for e in (1.0, 2.0, 3.0, 4.0)]
    assert outs == pytest.approx(
        [1 / 3, 1.0, 2.0, 3.0]
    )  # mean of (0,0,1), (0,1,2), (1,2,3), (2,3,4)
    const = PIDController(1.25, 0.75, 0.3, n=40)
    for _ in range(45):
        out = const.step(0.5)
    assert out == pytest.approx((1.25 + 0.75) * 0.5)  # full window, no derivative
    const.reset()
    assert const.integral == 0.0
    with pytest.raises(ValueError, match="window"):
        PIDController(n=1)


def test_aim_point_to_the_right_gives_positive_steer() -> None:
    ctrl = WaypointController()
    right = np.array([[2.0, -1.0], [4.0, -2.0], [6.0, -3.0], [8.0, -4.0]])  # y < 0: right
    action = ctrl.control(right, speed=3.0)
    # aim = (3, −1.5): error = atan2(1.5, 3) / 90° (clockwise angle, normalised).
    a = math.degrees(math.atan2(1.5, 3.0)) / 90.0
    assert action[0] > 0
    n = ctrl.config.turn_n  # 2 s window: 20 steps at the env's 10 Hz
    assert n == 20
    assert action[0] == pytest.approx(1.25 * a + 0.75 * a / n + 0.3 * a, rel=1e-6)
    ctrl.reset()
    left = right * np.array([1.0, -1.0])
    assert ctrl.control(left, speed=3.0)[0] == pytest.approx(-action[0], rel=1e-6)
    ctrl.reset()
    straight = np.array([[2.0, 0.0], [4.0, 0.0], [6.0, 0.0], [8.0, 0.0]])
    assert ctrl.control(straight, speed=3.0)[0] == 0.0


def test_throttle_desired_speed_and_cap() -> None:
    ctrl = WaypointController()
    wp = np.array([[1.0, 0.0], [3.0, 0.0], [5.0, 0.0], [7.0, 0.0]])  # v̂ = 2·2 = 4 m/s
    action = ctrl.control(wp, speed=0.0)
    assert ctrl.last["desired_speed"] == pytest.approx(4.0)
    # Speed PID on clip(4 − 0, 0, 0.25) = 0.25 → 5·0.25 + … > 0.75 → capped.
    assert action.tolist() == pytest.approx([0.0, 0.75, 0.0])
    ctrl.reset()
    action = ctrl.control(wp, speed=3.95)  # delta 0.05: 5·.05 + .5·.05/20 + 1·.05
    assert action[1] == pytest.approx(0.25 + 0.00125 + 0.05, rel=1e-5)
    assert action[2] == 0.0


def test_brake_rules() -> None:
    ctrl = WaypointController()
    crawl = np.array([[0.05, 0.0], [0.2, 0.0], [0.3, 0.0], [0.4, 0.0]])  # v̂ = 0.3 < 0.4
    assert ctrl.control(crawl, speed=0.0).tolist() == pytest.approx([0.0, 0.0, 1.0])
    wp = np.array([[1.0, 0.0], [3.0, 0.0], [5.0, 0.0], [7.0, 0.0]])  # v̂ = 4
    ctrl.reset()
    assert ctrl.control(wp, speed=4.5)[2] == 1.0  # 4.5 / 4 = 1.125 > 1.1
    ctrl.reset()
    action = ctrl.control(wp, speed=4.3)  # 1.075: no brake, delta clipped to 0
    assert action[2] == 0.0 and action[1] == 0.0
    ctrl.reset()
    standing = np.zeros((4, 2))
    assert ctrl.control(standing, speed=0.0)[2] == 1.0


def test_action_bounds_dtype_and_errors() -> None:
    ctrl = WaypointController()
    hard_right = np.array([[0.1, -5.0], [0.2, -10.0], [0.3, -12.0], [0.4, -14.0]])
    for _ in range(50):
        action = ctrl.control(hard_right, speed=1.0)
    assert action.dtype == np.float32 and action.shape == (3,)
    assert action[0] == 1.0  # clipped
    assert 0.0 <= action[1] <= 0.75 and action[2] in (0.0, 1.0)
    with pytest.raises(ValueError, match="shape"):
        ctrl.control(np.zeros((4, 3)), 0.0)
    with pytest.raises(ValueError, match="finite"):
        ctrl.control(np.full((4, 2), np.nan), 0.0)
    with pytest.raises(ValueError, match="max_throttle"):
        ControllerConfig(max_throttle=1.5)


def test_reset_restores_initial_behaviour() -> None:
    ctrl = WaypointController()
    wp = np.array([[2.0, -1.0], [4.0, -2.0], [6.0, -3.0], [8.0, -4.0]])
    first = ctrl.control(wp, 2.0)
    second = ctrl.control(wp, 2.0)
    assert not np.array_equal(first, second)  # integral and derivative changed
    ctrl.reset()
    assert np.array_equal(ctrl.control(wp, 2.0), first)


def _straight(step: float, lateral: float = 0.0) -> np.ndarray:
    """Four waypoints ``step`` m apart ahead, ``lateral`` m to the left per step."""
    return np.array([[step * k, lateral * k] for k in range(1, 5)], dtype=np.float64)


def test_no_steering_while_standing_even_with_waypoints_behind_the_axle() -> None:
    # A standing model predicts waypoints around the rear axle (measured: (−0.16, +0.08) m),
    # an aim angle of about 150°: TransFuser's controller locks the steering for the whole stop.
    behind = np.array([[-0.16, 0.08], [-0.15, 0.09], [-0.16, 0.08], [-0.15, 0.08]])
    ctrl = WaypointController()
    steers = [float(ctrl.control(behind, speed=0.0)[0]) for _ in range(50)]
    assert steers == [0.0] * 50
    assert ctrl.turn_pid.integral == 0.0


def test_no_steering_for_an_aim_point_closer_than_half_a_metre() -> None:
    ctrl = WaypointController()
    near = np.array([[0.2, 0.2], [0.4, 0.3], [0.6, 0.4], [0.8, 0.5]])  # aim ≈ (0.3, 0.25) m
    assert float(ctrl.control(near, speed=2.0)[0]) == 0.0
    assert float(ctrl.control(_straight(1.0, 0.5), speed=2.0)[0]) < 0.0  # left, far enough


def test_moving_off_after_a_stop_resets_the_turn_pid() -> None:
    ctrl, fresh = WaypointController(), WaypointController()
    for _ in range(15):
        ctrl.control(_straight(2.0, -1.0), speed=4.0)  # a long right turn fills the integral
    assert ctrl.turn_pid.integral > 0.1
    ctrl.control(_straight(0.0), speed=0.0)  # one standing step
    fresh.control(_straight(0.0), speed=0.0)
    left = _straight(2.0, 0.5)
    assert ctrl.control(left, speed=1.0)[0] == fresh.control(left, speed=1.0)[0]


def test_an_overspeed_brake_holds_until_the_desired_speed() -> None:
    wp = _straight(2.5)  # desired speed 5 m/s
    ctrl = WaypointController()
    assert ctrl.control(wp, speed=5.3)[2] == 0.0  # ratio 1.06: below the 1.1 threshold
    assert ctrl.control(wp, speed=5.6)[2] == 1.0  # 1.12: brake
    assert ctrl.control(wp, speed=5.3)[2] == 1.0  # 1.06: held (TransFuser would throttle)
    assert ctrl.control(wp, speed=4.9)[2] == 0.0  # 0.98: released
    assert ctrl.control(wp, speed=5.3)[2] == 0.0
    transfuser = WaypointController(ControllerConfig.transfuser())
    assert [transfuser.control(wp, speed=v)[2] for v in (5.6, 5.3)] == [1.0, 0.0]
    with pytest.raises(ValueError, match="brake_release_ratio"):
        ControllerConfig(brake_release_ratio=1.2)


def test_the_transfuser_controller_steers_standing_as_transfuser_does() -> None:
    behind = np.array([[-0.16, 0.08], [-0.15, 0.09], [-0.16, 0.08], [-0.15, 0.08]])
    ctrl = WaypointController(ControllerConfig.transfuser())
    assert abs(float(ctrl.control(behind, speed=0.0)[0])) == 1.0  # full lock at a standstill
