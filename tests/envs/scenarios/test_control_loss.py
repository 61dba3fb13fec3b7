"""ControlLoss (LB1.0 Scenario1): three flat debris props 12/46/72 m along the lane, driven over
without a collision, seen by the camera and both segmentations, below the LiDAR's split."""

import math

import numpy as np
import pytest

from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.envs.scenarios.control_loss import DEBRIS_DISTANCES, ControlLoss
from pcsg_bench.envs.sensors.scene import SEG_OTHER, SEG_ROAD
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import (
    APPROACH_LANE,
    approach_route,
    collisions,
    drive,
    scenario_env,
)


def test_debris_lies_12_46_72_m_along_the_lane_from_the_trigger():
    town = tiny_town("signal")
    route = approach_route(town)
    sc = build_scenario({"name": "Scenario1", "at": 2.0}, route, town)
    assert isinstance(sc, ControlLoss) and DEBRIS_DISTANCES == (12.0, 46.0, 72.0)
    # The route starts at s = 5 on the approach lane: the trigger's waypoint is at s = 7.
    assert [p.lane for p in sc.points] == [APPROACH_LANE] * 3
    assert [round(p.s, 6) for p in sc.points] == [19.0, 53.0, 79.0]


def test_debris_clamped_at_a_junction_cannot_spawn():
    town = tiny_town("signal")
    route = approach_route(town)
    # 60 m along: the second and third props both stop at the junction's first metre.
    with pytest.raises(ScenarioSetupError, match="spawn into another prop"):
        build_scenario({"name": "Scenario1", "at": 55.0}, route, town)


def test_debris_is_driven_over_without_any_collision():
    env = scenario_env([{"name": "Scenario1", "at": 2.0}])
    world = env.world
    assert len(world.flat_props) == 3 and not world.obstacles
    over = []

    def record(env):
        ego = env.world.ego
        over.append(any(math.dist(ego.position, p.position) < 1.5 for p in env.world.flat_props))

    events = drive(env, until=lambda e: e.criteria.route_completion_m > 90.0, on_step=record)
    assert any(over), "the ego never drove over the debris"
    assert collisions(events) == []


def _without_debris(env, fn):
    world = env.world
    props, world.flat_props = world.flat_props, []
    try:
        return fn()
    finally:
        world.flat_props = props


def test_debris_is_seen_by_the_camera_and_the_segmentation_but_not_above_the_lidar_split():
    env = scenario_env([{"name": "Scenario1", "at": 2.0}], sensors="paper")
    with_obs, with_labels = env._observation(), env.labels()
    bare_obs = _without_debris(env, env._observation)
    bare_labels = _without_debris(env, env.labels)
    changed = np.any(with_obs["rgb"] != bare_obs["rgb"], axis=-1)
    assert changed.sum() > 80, "the first debris (14 m ahead) is not in the camera"
    for key in ("seg_front", "seg_topdown"):
        diff = with_labels[key] != bare_labels[key]
        assert diff.sum() > 20, f"no debris in {key}"
        assert set(np.unique(with_labels[key][diff])) == {SEG_OTHER}
        assert set(np.unique(bare_labels[key][diff])) <= {SEG_ROAD, SEG_OTHER}
    lidar, bare = with_obs["lidar_bev"], bare_obs["lidar_bev"]
    assert np.array_equal(lidar[1], bare[1]), "debris returns above the ground split"
