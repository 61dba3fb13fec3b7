"""VehicleTurningRoute (LB1.0 Scenario4): the cyclist's place after the turn, its release
distance, its ride at up to 10 m/s and its removal 5 s after crossing."""

import math

import numpy as np
import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.envs.scenarios.vehicle_turning_route import (
    COAST_TIME,
    CYCLIST_ACCELERATION,
    TARGET_SPEED,
)
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, collisions, drive, scenario_env

LANE = 3.5


def test_only_before_a_turn():
    town = tiny_town("signal")
    with pytest.raises(ScenarioSetupError, match="left or right turn"):
        build_scenario({"name": "Scenario4", "at": 2.0}, approach_route(town, "S"), town)
    assert build_scenario({"name": "Scenario4", "at": 2.0}, approach_route(town, "L"), town)


@pytest.mark.parametrize("turn", ["L", "R"])
def test_the_cyclist_waits_at_the_curb_9_m_past_the_turn(turn):
    town = tiny_town("signal")
    route = approach_route(town, turn)
    sc = build_scenario({"name": "Scenario4", "at": 2.0}, route, town)
    assert sc.subtype() == {"L": "S4left", "R": "S4right"}[turn]
    assert sc.n == 1  # a one-lane exit with the sidewalk beside it
    cx, cy, yaw = sc.pose
    # The exit road's first point, 8 m + n m along it, one lane width to the right.
    exit_i = next(i for i, lane in enumerate(route.dense_lane) if i > route.junction_spans()[0][1])
    lane = int(route.dense_lane[exit_i])
    exit_s = next(h.s for h in town.table.locate(*route.dense[exit_i], 1.0) if h.lane == lane)
    hits = [h for h in town.table.locate(cx, cy, 6.0) if h.lane == lane]
    assert hits and hits[0].lateral == pytest.approx(-LANE, abs=1e-6)  # right of the lane
    assert hits[0].s == pytest.approx(exit_s + 8.0 + 1.0, abs=1e-6)
    assert yaw == pytest.approx(hits[0].heading + math.pi / 2)  # facing across the road
    assert sc.travel == pytest.approx(LANE + 1.10 * LANE * 1)
    assert sc.release_distance == pytest.approx(13.0 + sc.travel)


def test_released_13_m_plus_its_crossing_ahead_rides_at_up_to_10_m_s_then_goes():
    env = scenario_env([{"name": "Scenario4", "at": 2.0}], turns="R")
    sc = env.world.scenarios.scenarios[0]
    log = []

    def record(env):
        if sc.triggered and sc.bike in env.world.pedestrians.peds:
            log.append(
                (env.world.time, env.world.scenarios.progress.s, sc.bike.speed, sc.bike.d, sc.phase)
            )

    drive(env, RouteFollower(2.0), until=lambda e: sc.done, on_step=record, steps=2000)
    assert sc.done
    moving = [row for row in log if row[2] > 0]
    s0 = moving[0][1]
    assert sc.cyclist_s - sc.release_distance < s0 <= sc.cyclist_s - sc.release_distance + 1.0
    speeds = [row[2] for row in moving]
    assert max(speeds) <= TARGET_SPEED + 1e-9
    assert speeds[1] - speeds[0] == pytest.approx(CYCLIST_ACCELERATION * env.world.dt)
    coast = next(row for row in log if row[4] == "coasting")
    assert coast[3] >= sc.travel
    assert log[-1][0] - coast[0] == pytest.approx(COAST_TIME, abs=0.15)
    assert sc.bike not in env.world.pedestrians.peds


def test_a_cyclist_riding_into_a_car_on_its_crossing_is_a_vehicle_collision():
    # A turning car meets LB1.0's cyclist only when fast (it is released about 20 m ahead and
    # crosses in 2 s); here a car stands on its crossing as it sets off.
    env = scenario_env([{"name": "Scenario4", "at": 2.0}], turns="R")
    sc = env.world.scenarios.scenarios[0]
    drive(env, RouteFollower(3.0), until=lambda e: sc.triggered and sc.phase == "riding")
    ego, bike = env.world.ego, sc.bike
    ego.position[:] = bike.position + 4.0 * np.array(
        [math.cos(bike.heading), math.sin(bike.heading)]
    )
    ego.heading, ego.speed = bike.heading + math.pi / 2, 0.0
    events = []
    for _ in range(40):
        events += env.step([0.0, 0.0, 1.0])[4]["events"]
    kinds = [e["type"] for e in collisions(events)]
    assert kinds == ["collisions_vehicle"]  # a cyclist is a vehicle (LB1.0)
