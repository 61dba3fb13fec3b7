"""DynamicObjectCrossing (LB1.0 Scenario3): the walker's place, release distance, speed and walk."""

import math

import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.scenarios import build_scenario
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, collisions, drive, scenario_env

LANE = 3.5  # the tiny towns' lane width [m]


def test_walker_and_blocker_places_on_a_one_lane_road():
    town = tiny_town("signal")
    sc = build_scenario({"name": "Scenario3", "at": 2.0}, approach_route(town), town)
    # One lane and the sidewalk to its right: n = 2, 12 m along, one lane width to the right.
    assert sc.n == 2
    wx, wy, yaw = sc.walker_pose
    assert (wx, wy) == pytest.approx((101.75 + LANE, 9.5 + 7.0 + 12.0))
    assert yaw == pytest.approx(math.pi)  # the approach runs north: facing west, across
    bx, by, _ = sc.blocker_pose  # 0.9 of the way from the trigger's waypoint to the walker
    assert (bx, by) == pytest.approx((101.75 + 0.9 * LANE, 16.5 + 0.9 * 12.0))
    assert sc.speed == pytest.approx(3.0 + 0.4 * 2)
    assert sc.release_distance == pytest.approx(12.0 + 2)
    assert sc.cross == pytest.approx(LANE + 1.25 * LANE * 2)


def test_from_the_left_lane_of_two_the_walker_crosses_farther_and_faster():
    town = tiny_town("signal", two_lane=True)
    route = approach_route(town)
    sc = build_scenario({"name": "Scenario3", "at": 2.0}, route, town)
    ref = sc.reference()
    assert town.lane_info[ref.lane].right is not None  # the route keeps the left lane
    assert sc.n == 3 and sc.speed == pytest.approx(3.0 + 0.4 * 3)
    assert sc.release_distance == pytest.approx(15.0)
    wx, wy, _ = sc.walker_pose
    ahead = (wx - ref.x) * math.cos(ref.heading) + (wy - ref.y) * math.sin(ref.heading)
    right = (wx - ref.x) * math.sin(ref.heading) - (wy - ref.y) * math.cos(ref.heading)
    assert ahead == pytest.approx(13.5) and right == pytest.approx(2 * LANE)


def test_nothing_appears_before_the_trigger_and_the_walker_goes_at_once():
    env = scenario_env([{"name": "Scenario3", "at": 20.0}])
    sc = env.world.scenarios.scenarios[0]
    for _ in range(300):  # 30 s standing before the trigger: nothing happens (position, not time)
        env.step([0.0, 0.0, 1.0])
    assert not sc.triggered and not env.world.pedestrians.peds and not env.world.obstacles
    seen = {}

    def record(env):
        if sc.triggered and "release" not in seen and sc.walker.speed > 0:
            seen["release"] = (sc.walker_s - env.world.scenarios.progress.s, sc.walker.speed)

    drive(env, RouteFollower(3.0, stop_at=22.0), until=lambda e: "release" in seen, on_step=record)
    gap, speed = seen["release"]
    assert 0.0 < gap < sc.release_distance  # released within 12 + n m before it
    assert speed == pytest.approx(3.8)
    assert sc.blocker in env.world.obstacles  # the vending machine appeared with it


def test_the_walker_crosses_one_and_a_half_widths_in_front_of_a_waiting_ego_then_both_go():
    env = scenario_env([{"name": "Scenario3", "at": 10.0}])
    sc = env.world.scenarios.scenarios[0]
    walked = []
    events = drive(
        env,
        RouteFollower(3.0, stop_at=11.0),
        until=lambda e: sc.done,
        on_step=lambda e: walked.append(sc.walker.d) if sc.triggered else None,
        steps=1500,
    )
    assert sc.done and collisions(events) == []
    assert max(walked) == pytest.approx(1.5 * sc.cross, abs=0.4)  # never past 1.5 widths
    assert sc.walker not in env.world.pedestrians.peds and sc.blocker not in env.world.obstacles


def test_a_fast_driver_that_ignores_the_walker_hits_it():
    # The walker reaches the ego's lane as a car at about 10 m/s gets there (slower ones pass
    # behind it: LB1.0's timing).
    env = scenario_env([{"name": "Scenario3", "at": 40.0}])
    events = drive(env, RouteFollower(10.0), until=lambda e: e.world.scenarios.scenarios[0].done)
    assert [e["type"] for e in collisions(events)] == ["collisions_pedestrian"]
