"""Ego kinematics: distances, braking, steering sign, limits."""

import math

import pytest

from pcsg_bench.envs.actors.ego import EgoSpec, EgoVehicle

FRICTIONLESS = EgoSpec(rolling_resistance=0.0, drag=0.0)


def drive(ego: EgoVehicle, control, seconds: float, dt: float = 0.1) -> None:
    for _ in range(round(seconds / dt)):
        ego.apply_control(*control)
        ego.step(dt)


def test_constant_speed_distance():
    ego = EgoVehicle(FRICTIONLESS, (0.0, 0.0), 0.0, speed=10.0)
    drive(ego, (0.0, 0.0, 0.0), 2.0)
    assert ego.position[0] == pytest.approx(20.0, abs=1e-9)
    assert ego.position[1] == pytest.approx(0.0, abs=1e-9)
    assert ego.odometer == pytest.approx(20.0, abs=1e-9)
    assert ego.speed == pytest.approx(10.0)


def test_full_throttle_and_full_brake():
    ego = EgoVehicle(FRICTIONLESS, (0.0, 0.0), 0.0)
    drive(ego, (0.0, 1.0, 0.0), 0.1)
    # a = max_accel * (1 - v / top_speed), integrated over 2 sub-steps.
    assert 0.3 < ego.speed <= FRICTIONLESS.max_accel * 0.1
    ego = EgoVehicle(FRICTIONLESS, (0.0, 0.0), 0.0, speed=10.0)
    drive(ego, (0.0, 0.0, 1.0), 3.0)
    assert ego.speed == 0.0  # floored: never reverses
    assert ego.position[0] == pytest.approx(10.0**2 / (2 * FRICTIONLESS.max_brake), abs=1e-6)


def test_positive_steer_turns_right_with_the_bicycle_radius():
    ego = EgoVehicle(FRICTIONLESS, (0.0, 0.0), 0.0, speed=5.0)
    drive(ego, (0.5, 0.0, 0.0), 1.0)
    assert ego.heading < 0  # right turn = clockwise in the y-up world frame
    delta = 0.5 * math.radians(FRICTIONLESS.max_wheel_angle_deg)
    expected_yaw_rate = -5.0 * math.tan(delta) / FRICTIONLESS.wheelbase
    assert ego.heading == pytest.approx(expected_yaw_rate * 1.0, rel=1e-6)


def test_rolling_resistance_slows_a_coasting_car():
    ego = EgoVehicle(EgoSpec(), (0.0, 0.0), 0.0, speed=10.0)
    drive(ego, (0.0, 0.0, 0.0), 5.0)
    assert 8.0 < ego.speed < 10.0


def test_rear_axle_is_behind_the_centre():
    ego = EgoVehicle(EgoSpec(), (10.0, 0.0), math.pi / 2)
    x, y = ego.rear_axle
    assert x == pytest.approx(10.0) and y == pytest.approx(-EgoSpec().rear_axle_offset)


def test_invalid_spec():
    with pytest.raises(ValueError, match="max_wheel_angle"):
        EgoSpec(max_wheel_angle_deg=90)
