"""The expert's forecasts use observable state and the map only, never intentions."""

import numpy as np
import pytest

from pcsg_bench.expert.forecast import StateForecaster
from tests.conftest import center_junction, empty_world, tiny_town

TIMES = np.arange(0.0, 4.01, 0.25)


def _approaching(distance: float, speed: float):
    """A tiny signal town and a car ``distance`` m before its centre junction's stop line."""
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    lane = j.arms[next(iter(j.arms))].in_lanes[0]
    length = town.table.length[lane]
    return town, world.traffic.new_vehicle(lane, length - distance, speed=speed), lane


def test_a_car_before_a_junction_is_forecast_along_every_legal_successor():
    town, v, lane = _approaching(10.0, 8.0)
    v.accel = 0.0
    times = TIMES
    branches = StateForecaster(town).vehicle(v, times)
    assert len(branches) == len(town.lane_info[lane].successors) == 3  # left, straight, right
    # Same start, 32 m of travel along each; the branches part inside the junction.
    for b in branches:
        assert b.shape == (len(times), 2)
        assert np.allclose(b[0], v.position)
    ends = np.array([b[-1] for b in branches])
    assert np.min(np.linalg.norm(ends[:, None] - ends[None], axis=2) + np.eye(3) * 99) > 5.0


def test_the_forecast_ignores_the_planned_movement_and_scenario_flags():
    town, v, lane = _approaching(10.0, 8.0)
    times = TIMES
    forecaster = StateForecaster(town)
    before = forecaster.vehicle(v, times)
    v.next_connector = town.lane_info[lane].successors[-1]
    v.ignores_rules = True
    v.target_speed = 20.0
    after = forecaster.vehicle(v, times)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


def test_a_braking_car_is_forecast_to_stop_and_never_reverses():
    town, v, _ = _approaching(40.0, 8.0)
    v.accel = -4.0
    times = TIMES
    (path,) = StateForecaster(town).vehicle(v, times)  # stops 8 m on: before the junction
    travelled = np.linalg.norm(path - path[0], axis=1)
    assert travelled[-1] == pytest.approx(8.0**2 / (2 * 4.0), abs=0.05)
    assert np.all(np.diff(travelled) >= -1e-9)
