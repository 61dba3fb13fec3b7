"""Labels: light state, stop line, stop sign, and segmentations that agree with the geometry."""

import math

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.sensors.scene import SEG_OBJECT, SEG_OTHER, SEG_ROAD, SEG_TERRAIN
from pcsg_bench.envs.sensors.suite import SensorSuite
from tests.conftest import center_junction, force_signal
from tests.envs.sensors.sensor_scenes import APPROACH_ARM, APPROACH_LANE, add_box, quiet_world


def test_labels_follow_the_contract_shapes_and_dtypes():
    world = quiet_world("signal", ego_s=62.0)
    for preset, (h, w, b) in (("paper", (300, 400, 256)), ("small", (96, 128, 128))):
        lab = SensorSuite(preset).labels(world)
        assert set(lab) == {"seg_front", "seg_topdown", "traffic_light", "stop_sign", "stop_line"}
        assert lab["seg_front"].shape == (h, w) and lab["seg_front"].dtype == np.uint8
        assert lab["seg_topdown"].shape == (b, b) and lab["seg_topdown"].dtype == np.uint8
        assert lab["traffic_light"].dtype == np.int8 and lab["stop_sign"].dtype == np.int8
        assert lab["stop_line"].shape == (2, 2) and lab["stop_line"].dtype == np.float32
        assert lab["seg_front"].max() <= 3 and lab["seg_topdown"].max() <= 3


def test_traffic_light_and_stop_line_of_the_approach():
    world = quiet_world("signal", ego_s=62.0)
    suite = SensorSuite("small")
    junction = center_junction(world.town)
    for state in (RED, YELLOW, GREEN):
        force_signal(world, junction.id, APPROACH_ARM, state, hold=1.0)
        assert suite.labels(world)["traffic_light"] == state
    # The stop line lies across the approach at y = 90.5; the rear axle is at y = 9.5 + 62 - 1.4.
    line = suite.labels(world)["stop_line"]
    assert np.allclose(line, [[90.5 - 70.1, 1.75], [90.5 - 70.1, -1.75]], atol=1e-4)
    ego = world.ego
    arm = junction.arms[APPROACH_ARM]
    assert np.allclose(line, world_to_ego(arm.stop_line, ego.rear_axle, ego.heading), atol=1e-5)
    # 58 m before the line: beyond the 30 m label range.
    far = quiet_world("signal", ego_s=20.0)
    lab = suite.labels(far)
    assert lab["traffic_light"] == 3 and np.isnan(lab["stop_line"]).all()


def test_stop_controlled_and_uncontrolled_approaches():
    suite = SensorSuite("small")
    stop = suite.labels(quiet_world("all_way_stop", ego_s=62.0))
    assert stop["traffic_light"] == 3
    assert np.allclose(stop["stop_line"][:, 0], 20.4, atol=1e-4)
    free = suite.labels(quiet_world("priority_right", ego_s=62.0))
    assert free["traffic_light"] == 3 and np.isnan(free["stop_line"]).all()


def test_stop_sign_label_is_the_criteria_stop_pending():
    env = gym.make("PCSGUrban-v0", suite="smoke", route="smoke/stop-right").unwrapped
    obs, _ = env.reset(seed=0)
    agent = RouteFollower(6.0)
    agent.bind(env)
    suite = SensorSuite("small")
    seen = set()
    for step in range(230):
        obs, *_ = env.step(agent.act(obs))
        if step >= 160:
            label = int(suite.labels(env.world, env.criteria)["stop_sign"])
            assert label == int(env.criteria.stop_pending)
            seen.add(label)
    assert seen == {0, 1}
    assert suite.labels(env.world)["stop_sign"] == 0  # no criteria: no stop to serve


def _pixel(suite, world, x, y, z):
    """(row, col) of an ego-frame point in the camera image."""
    u, v, depth = suite.camera.project(np.array([[x, y, z]]), world.ego.spec.rear_axle_offset)[0]
    assert depth > 0 and 0 <= u < suite.camera.width and 0 <= v < suite.camera.height
    return int(v), int(u)


def test_front_segmentation_agrees_with_the_geometry():
    world = quiet_world("signal", ego_s=20.0)
    add_box(world, 14.0, 0.0, 4.6, 1.9, 1.5, "broken_down_car")
    suite = SensorSuite("paper")
    seg = suite.labels(world)["seg_front"]
    # Sky above the horizon in the top row; the road under the ego's lane at the bottom.
    assert np.all(seg[0] == SEG_OTHER)
    assert seg[-1, suite.camera.width // 2] == SEG_ROAD
    assert seg[_pixel(suite, world, 10.0, 0.0, 0.0)] == SEG_ROAD
    # The car (its rear face at x = 11.7).
    assert seg[_pixel(suite, world, 11.7, 0.0, 0.7)] == SEG_OBJECT
    # The sidewalk right of the carriageway (3.5 m from the centre line, the ego 1.75 m right of
    # it): ego-frame y = -(1.75 + 1.5) is its middle.
    assert seg[_pixel(suite, world, 12.0, -3.25, 0.0)] == SEG_TERRAIN
    # A building face: the nearest building right of the street, 4 m up its street-side face.
    town = world.town
    ego = world.ego
    ahead = [
        b for b in town.buildings if b[0] - b[2] > 103.5 and b[1] - b[3] < ego.position[1] + 25
    ]
    b = min(ahead, key=lambda b: b[0] - b[2])
    face_y = float(np.clip(ego.position[1] + 25, b[1] - b[3] + 1, b[1] + b[3] - 1))
    p = world_to_ego(np.array([b[0] - b[2], face_y]), ego.rear_axle, ego.heading)
    assert seg[_pixel(suite, world, p[0], p[1], 4.0)] == SEG_OTHER
    rgb = suite.observe(world)["rgb"]
    assert tuple(rgb[_pixel(suite, world, p[0], p[1], 4.0)]) != tuple(rgb[0, 0])


def test_topdown_segmentation_agrees_with_the_geometry():
    world = quiet_world("signal", ego_s=62.0)
    add_box(world, 10.0, 0.0, 4.6, 1.9, 1.5, "broken_down_car")
    suite = SensorSuite("paper")
    seg = suite.labels(world)["seg_topdown"]

    def cell(x, y):
        return seg[math.floor((32 - x) * 8), math.floor((16 - y) * 8)]

    assert cell(5.0, 0.0) == SEG_ROAD  # the ego's lane
    assert cell(10.0, 0.0) == SEG_OBJECT and cell(12.2, 0.9) == SEG_OBJECT  # the car
    assert cell(12.5, 0.0) == SEG_ROAD  # just beyond its front (x = 12.3)
    assert cell(5.0, -3.25) == SEG_TERRAIN  # sidewalk
    assert SEG_OTHER in seg[math.floor((32 - 5.0) * 8), 112:117]  # centre line at y = 1.75
    assert cell(20.4 - 0.05, 0.0) == SEG_OTHER  # the stop line (0.4 m wide at x = 20.4)
    assert cell(21.0, 0.0) == SEG_ROAD  # between the stop line and the crosswalk (1 m on)


@pytest.mark.parametrize("preset", ["paper", "small"])
def test_labels_reuse_of_the_observation_pass_is_exact(preset):
    world = quiet_world("signal", ego_s=50.0)
    add_box(world, 12.0, 1.0, 4.6, 1.9, 1.5, "broken_down_car")
    cached = SensorSuite(preset)
    cached.observe(world)
    a = cached.labels(world)
    b = SensorSuite(preset).labels(world)
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    # A change after observe() (a moved actor) is not served from the cache.
    world.obstacles[0].position[0] += 1.0
    c = cached.labels(world)
    d = SensorSuite(preset).labels(world)
    assert np.array_equal(c["seg_front"], d["seg_front"])
    assert not np.array_equal(a["seg_front"], c["seg_front"])


def test_lane_under_the_ego_is_road():
    world = quiet_world("signal", ego_s=30.0)
    seg = SensorSuite("small").labels(world)["seg_topdown"]
    assert world.town.lane_info[APPROACH_LANE].kind == "road"
    # Ego-frame x in [4, 28], y = 0: the lane's centre ahead, all drivable.
    rows = np.arange(math.floor((32 - 28) * 4), math.floor((32 - 4) * 4))
    assert np.all(seg[rows, 64] == SEG_ROAD)
