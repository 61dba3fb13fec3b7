"""Front camera: pinhole geometry, occlusion, lit signal colour, near-plane clipping."""

import math

import numpy as np
import pytest

from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.sensors.camera import Camera, CameraConfig
from pcsg_bench.envs.sensors.scene import (
    HEAD_DEPTH,
    LAMP_SPACING,
    SEG_OBJECT,
    SEG_OTHER,
    SEG_ROAD,
    get_static_scene,
)
from pcsg_bench.envs.sensors.suite import SensorSuite
from tests.conftest import center_junction, force_signal
from tests.envs.sensors.sensor_scenes import APPROACH_ARM, APPROACH_LANE, add_box, quiet_world

LAMP_ON = {RED: (255, 38, 30), YELLOW: (255, 200, 0), GREEN: (40, 235, 90)}
LAMP_OFF = (58, 56, 50)


def test_vehicle_ten_metres_ahead_is_centred_with_the_pinhole_size():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("paper")
    cam = suite.camera
    ego = world.ego
    # The camera sits 1.3 m ahead of the footprint centre; put the car's rear face 10 m ahead.
    cam_s = 20.0 + cam.config.forward_offset
    car = world.traffic.new_vehicle(APPROACH_LANE, 40.0, speed=0.0)
    length, width, height = car.LENGTH, car.WIDTH, car.height
    car.s = cam_s + 10.0 + length / 2
    car.set_pose(*world.town.table.pose(APPROACH_LANE, car.s))
    assert abs(car.heading - ego.heading) < 1e-9
    seg = suite.labels(world)["seg_front"]
    rows, cols = np.nonzero(seg == SEG_OBJECT)
    f, cx, cy, zc = cam.f, cam.cx, cam.cy, cam.config.height
    assert f == pytest.approx(200.0 / math.tan(math.radians(50.0)))
    # Centred: the columns span the projected width symmetrically about the principal point.
    assert (cols.min() + cols.max() + 1) / 2 == pytest.approx(cx, abs=0.5)
    assert cols.max() + 1 - cols.min() == pytest.approx(f * width / 10.0, abs=1.0)
    # Height: from the ground contact at 10 m up to the roof's far edge (the camera looks down
    # on a car lower than itself); the rear face alone spans f * height / 10 pixels.
    bottom = cy + f * zc / 10.0
    top = cy - f * (height - zc) / (10.0 + length)
    assert rows.max() + 1 == pytest.approx(bottom, abs=1.0)
    assert rows.min() == pytest.approx(top, abs=1.0)
    face_top = cy - f * (height - zc) / 10.0
    assert (bottom - face_top) == pytest.approx(f * height / 10.0)
    # The rear face's pixels are the car's paint, not the road below.
    col = int(cx)
    face_rows = np.arange(math.ceil(face_top - 0.5), math.ceil(bottom - 0.5))
    assert np.all(seg[face_rows, col] == SEG_OBJECT)
    assert seg[face_rows.max() + 1, col] == SEG_ROAD


def test_hidden_object_is_invisible_to_camera_and_lidar():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("paper")
    wall = add_box(world, 12.0, 0.0, 1.0, 3.0, 3.0, "barrier")
    cone = add_box(world, 18.0, 0.0, 0.4, 0.4, 0.7, "cone")

    def cone_points() -> int:
        pts = suite.point_cloud(world)
        return int(np.sum((np.abs(pts[:, 0] - 18.0) < 0.3) & (np.abs(pts[:, 1]) < 0.3)))

    hidden_rgb = suite.observe(world)["rgb"].copy()
    hidden_points = cone_points()
    world.obstacles.remove(cone)
    without_cone = suite.observe(world)["rgb"]
    assert hidden_points == 0
    assert np.array_equal(hidden_rgb, without_cone)
    # Without the wall, the same cone is seen by both sensors.
    world.obstacles.remove(wall)
    world.obstacles.append(cone)
    assert cone_points() > 0
    assert not np.array_equal(suite.observe(world)["rgb"], without_cone)


def lamp_pixels(suite, world):
    """Image pixels (row, col) of the red, yellow and green lamp centres of the light ahead."""
    junction = center_junction(world.town)
    arm = junction.arms[APPROACH_ARM]
    head = np.array(arm.signal_head)
    u = np.array([0.0, -1.0])  # the south arm's head faces south, towards the approach
    ego = world.ego
    c, s = math.cos(ego.heading), math.sin(ego.heading)
    rx, ry = ego.rear_axle
    out = {}
    for state, dz in ((RED, LAMP_SPACING), (YELLOW, 0.0), (GREEN, -LAMP_SPACING)):
        p = head[:2] + u * (0.5 * HEAD_DEPTH + 0.01)
        dx, dy = p[0] - rx, p[1] - ry
        ego_pt = np.array([[dx * c + dy * s, -dx * s + dy * c, head[2] + dz]])
        uvz = suite.camera.project(ego_pt, ego.spec.rear_axle_offset)[0]
        out[state] = (int(uvz[1]), int(uvz[0]))
    return junction.id, out


def test_lit_lamp_follows_the_signal_and_lidar_sees_no_colour():
    world = quiet_world("signal", ego_s=62.0)  # stop line 19 m ahead
    suite = SensorSuite("paper")
    jid, pixels = lamp_pixels(suite, world)
    bevs = {}
    for state in (RED, YELLOW, GREEN):
        force_signal(world, jid, APPROACH_ARM, state, hold=1.0)
        obs = suite.observe(world)
        assert suite.labels(world)["traffic_light"] == state
        for lamp, (r, c) in pixels.items():
            expected = LAMP_ON[lamp] if lamp == state else LAMP_OFF
            assert tuple(obs["rgb"][r, c]) == expected, (state, lamp)
        bevs[state] = obs["lidar_bev"]
    assert np.array_equal(bevs[RED], bevs[GREEN])
    assert np.array_equal(bevs[RED], bevs[YELLOW])


def test_stop_sign_is_a_red_octagon_facing_the_approach():
    world = quiet_world("all_way_stop", ego_s=66.0)
    suite = SensorSuite("paper")
    arm = center_junction(world.town).arms[APPROACH_ARM]
    assert arm.stop_sign is not None
    ego = world.ego
    c, s = math.cos(ego.heading), math.sin(ego.heading)
    sign = suite_static_sign(world)
    dx, dy = sign.center[0] - ego.rear_axle[0], sign.center[1] - ego.rear_axle[1]
    # The plate hangs in front of its post, facing the approach (south).
    assert sign.center[1] < arm.stop_sign[1]
    assert sign.facing == (0.0, -1.0)
    # A point on the red field, between the white rim and the white bar.
    centre = np.array([[dx * c + dy * s, -dx * s + dy * c, sign.center[2] + 0.25]])
    u, v, _ = suite.camera.project(centre, ego.spec.rear_axle_offset)[0]
    rgb = suite.observe(world)["rgb"]
    assert tuple(rgb[int(v), int(u)]) == (200, 18, 22)
    assert suite.labels(world)["seg_front"][int(v), int(u)] == SEG_OTHER


def suite_static_sign(world):
    """The stop-sign fixture of the approach arm."""
    static = get_static_scene(world.town)
    jid = center_junction(world.town).id
    return next(f for f in static.stop_signs if f.junction == jid and f.arm == APPROACH_ARM)


def test_near_plane_clips_an_object_at_the_lens():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("small")
    # A tall box whose rear face is 0.05 m ahead of the camera (inside the near plane) fills the
    # whole lower image: everything below its top is the box, nothing crashes.
    cam_x = suite.camera.mount(world.ego.spec.rear_axle_offset)[0]
    add_box(world, cam_x + 0.05 + 1.0, 0.0, 2.0, 6.0, 4.0, "barrier")
    seg = suite.labels(world)["seg_front"]
    assert np.all(seg[suite.camera.r0 :] == SEG_OBJECT)


def test_camera_rejects_bad_config():
    with pytest.raises(ValueError, match="height"):
        CameraConfig(height=0.0)
    with pytest.raises(ValueError, match="near"):
        CameraConfig(near=0.0)
    with pytest.raises(ValueError, match="fov_deg"):
        Camera(400, 300, 200.0)
