"""LiDAR: the TransFuser BEV cells of known objects, the point cloud, noise, configuration."""

import math

import numpy as np
import pytest

from pcsg_bench.envs.sensors.lidar import Lidar, LidarConfig
from pcsg_bench.envs.sensors.suite import SensorSuite
from tests.envs.sensors.sensor_scenes import add_box, quiet_world


def test_object_8m_ahead_4m_left_fills_its_face_cells():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("paper")  # 8 cells/m: row = floor((32 - x) * 8), col = floor((16 - y) * 8)
    empty = suite.observe(world)["lidar_bev"]
    # A 1 m square box (1.5 m tall) centred 8 m ahead and 4 m left; the 1/16 m offset puts its
    # faces in the middle of cells (x in [7.5625, 8.5625], y in [3.5625, 4.5625]).
    add_box(world, 8.0625, 4.0625, 1.0, 1.0, 1.5)
    bev = suite.observe(world)["lidar_bev"]
    assert bev.shape == (2, 256, 256) and bev.dtype == np.float32
    # Its footprint covers rows 187..195 and cols 91..99. The LiDAR (2.7 m ahead of the rear
    # axle, on the centre line, 2.5 m high) sees the rear face (x = 7.5625: row 195) and the
    # right face (y = 3.5625: col 99) from top to bottom: each azimuth hitting a face puts a
    # column of channels into one cell, so every face cell saturates at 1.0 (but the 6 cm sliver
    # of the side face in row 187, narrower than the ray spacing there). Its downward rays also
    # hit the roof inside the footprint. No other cell gains a point above the split.
    footprint = np.zeros((256, 256), bool)
    footprint[187:196, 91:100] = True
    faces = np.zeros((256, 256), bool)
    faces[195, 91:100] = True
    faces[187:196, 99] = True
    saturated = faces.copy()
    saturated[187, 99] = False
    gained = bev[1] > empty[1]
    assert np.all(bev[1][saturated] == 1.0)
    assert not np.any(gained & ~footprint)
    assert np.any(gained & footprint & ~faces)  # roof returns
    # Below the split (0.2 m) it adds only the foot of its faces; the ground behind it, along the
    # rays from the LiDAR (its shadow), lost its returns.
    assert not np.any((bev[0] > empty[0]) & ~faces)
    assert np.any((bev[0] > empty[0]) & faces)
    lost = bev[0] < empty[0]
    assert lost.any()
    rows, cols = np.nonzero(lost)
    x = 32.0 - (rows + 0.5) / 8.0
    y = 16.0 - (cols + 0.5) / 8.0
    assert np.all(x > 7.4)
    angle = np.degrees(np.arctan2(y, x - 2.7))
    lo = math.degrees(math.atan2(3.53, 8.53 - 2.7))
    hi = math.degrees(math.atan2(4.53, 7.53 - 2.7))
    assert np.all((angle > lo - 2.0) & (angle < hi + 2.0))


def test_point_cloud_geometry():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("small")
    cfg = suite.lidar.config
    pts = suite.point_cloud(world)
    assert pts.ndim == 2 and pts.shape[1] == 3 and pts.dtype == np.float32
    n_az = round(360.0 / cfg.azimuth_resolution_deg)
    assert len(pts) <= cfg.channels * n_az
    lidar_x = suite.lidar.mount(world.ego.spec.rear_axle_offset)[0]
    r = np.hypot(pts[:, 0] - lidar_x, pts[:, 1])
    ground = pts[:, 2] == 0.0
    # The lowest channel (-30 deg) reaches the ground 2.5 / tan(30 deg) = 4.33 m away.
    assert r[ground].min() == pytest.approx(2.5 / math.tan(math.radians(30.0)), abs=1e-3)
    assert r.max() <= cfg.range + 1e-3
    assert np.all(pts[:, 2] >= 0.0)
    # In an empty street every downward ray of the forward half returns (ground or a solid).
    forward = pts[:, 0] > lidar_x + 0.5
    assert forward.sum() > 0.4 * len(pts)


def test_range_noise_is_off_by_default_and_deterministic_when_on():
    world = quiet_world("signal", ego_s=20.0)
    quiet = SensorSuite("small")
    noisy = SensorSuite("small", lidar=LidarConfig(range_noise_std=0.05, noise_seed=3))
    a = noisy.point_cloud(world)
    b = noisy.point_cloud(world)
    clean = quiet.point_cloud(world)
    assert np.array_equal(a, b)
    assert a.shape == clean.shape and not np.array_equal(a, clean)
    assert np.abs(a - clean).max() < 0.5
    assert np.array_equal(
        quiet.observe(world)["lidar_bev"], SensorSuite("small").observe(world)["lidar_bev"]
    )
    assert not np.array_equal(noisy.observe(world)["lidar_bev"], quiet.observe(world)["lidar_bev"])


def test_bev_fast_path_equals_casting_every_ray():
    world = quiet_world("signal", ego_s=60.0)
    add_box(world, 9.0, -1.0, 4.5, 1.9, 1.5, "broken_down_car")
    add_box(world, 14.0, 3.0, 0.5, 0.5, 1.8)
    suite = SensorSuite("paper")
    lidar = suite.lidar
    frame, _static, local = suite._scene(world)
    fast = lidar.bev(frame, local)
    # Reference: histogram of the full 360 deg point cloud (float64 coordinates).
    xl = lidar.mount(frame.rear_axle_offset)[0]
    keep = np.hypot(local.x - xl, local.y) - local.radius < lidar.config.range
    a, _c, d, z = lidar._all_returns(frame, local.take(np.flatnonzero(keep)), xl, lidar.azimuths)
    az = lidar.azimuths[a]
    x, y = xl + d * np.cos(az), d * np.sin(az)
    row, col = np.floor((32 - x) * 8), np.floor((16 - y) * 8)
    ok = (row >= 0) & (row < 256) & (col >= 0) & (col < 256)
    flat = (z[ok] > 0.2) * 65536 + row[ok].astype(int) * 256 + col[ok].astype(int)
    ref = np.minimum(np.bincount(flat, minlength=131072), 5).reshape(2, 256, 256) / 5.0
    assert np.array_equal(fast, ref.astype(np.float32))


def test_lidar_rejects_bad_config():
    with pytest.raises(ValueError, match="fov"):
        LidarConfig(lower_fov_deg=20.0, upper_fov_deg=10.0)
    with pytest.raises(ValueError, match="range_noise_std"):
        LidarConfig(range_noise_std=-1.0)
    with pytest.raises(ValueError, match="bev_size"):
        Lidar(None, 0, 8.0)
