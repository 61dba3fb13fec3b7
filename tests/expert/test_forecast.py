"""The expert's forecasts use observable state and the map only, never intentions."""

import numpy as np
import pytest

from pcsg_bench.expert.forecast import StateForecaster
from tests.conftest import center_junction, empty_world, tiny_town


def _approaching(world, junction, arm, distance, speed):
    lane = junction.arms[arm].in_lanes[0]
    length = world.town.table.length[lane]
    return world.traffic.new_vehicle(lane, length - distance, speed=speed), lane


def test_a_car_before_a_junction_is_forecast_along_every_legal_successor():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    arm = next(iter(j.arms))
    v, lane = _approaching(world, j, arm, 10.0, 8.0)
    v.accel = 0.0
    times = np.arange(0.0, 4.01, 0.25)
    branches = StateForecaster(town).vehicle(v, times)
    assert len(branches) == len(town.lane_info[lane].successors) == 3  # left, straight, right
    # Same start, 32 m of travel along each; the branches part inside the junction.
    for b in branches:
        assert b.shape == (len(times), 2)
        assert np.allclose(b[0], v.position)
    ends = np.array([b[-1] for b in branches])
    assert np.min(np.linalg.norm(ends[:, None] - ends[None], axis=2) + np.eye(3) * 99) > 5.0


def test_the_forecast_ignores_the_planned_movement_and_scenario_flags():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    arm = next(iter(j.arms))
    v, lane = _approaching(world, j, arm, 10.0, 8.0)
    times = np.arange(0.0, 4.01, 0.25)
    forecaster = StateForecaster(town)
    before = forecaster.vehicle(v, times)
    v.next_connector = town.lane_info[lane].successors[-1]
    v.ignores_rules = True
    v.target_speed = 20.0
    after = forecaster.vehicle(v, times)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


def test_a_braking_car_is_forecast_to_stop_and_never_reverses():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    v, _ = _approaching(world, j, next(iter(j.arms)), 40.0, 8.0)
    v.accel = -4.0
    times = np.arange(0.0, 4.01, 0.25)
    (path,) = StateForecaster(town).vehicle(v, times)  # stops 8 m on: before the junction
    travelled = np.linalg.norm(path - path[0], axis=1)
    assert travelled[-1] == pytest.approx(8.0**2 / (2 * 4.0), abs=0.05)
    assert np.all(np.diff(travelled) >= -1e-9)
