"""Geometric Fusion: the correspondence table against the camera, the fusion wiring, sizes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.checkpoint import load_checkpoint, save_checkpoint
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.transfuser import GeometricFusionConfig, TransFuserLoss
from pcsg_bench.agents.transfuser.geometric import (
    GeometricFusion,
    averaging_matrices,
    bev_cell_points,
    correspondence_table,
)
from pcsg_bench.envs.sensors import get_sensor_preset


def batch(cfg, b: int, seed: int = 0):
    return synthetic_batch(cfg.sensors, b, torch.Generator().manual_seed(seed))


def test_cell_points_follow_the_bev_grid() -> None:
    s = get_sensor_preset("paper")
    pts = bev_cell_points(s, (8, 8), num_heights=5, max_height=2.0)
    assert pts.shape == (64, 5, 3)
    # Row 0 farthest ahead (cell centre 30 m), column 0 farthest left (+14 m), 4 m cells.
    np.testing.assert_allclose(pts[0, :, :2], [[30.0, 14.0]] * 5)
    np.testing.assert_allclose(pts[63, 0], [2.0, -14.0, 0.0])
    np.testing.assert_allclose(pts[0, :, 2], [0.0, 0.5, 1.0, 1.5, 2.0])
    sub = bev_cell_points(s, (8, 8), 1, 0.0, cell_samples=2)
    np.testing.assert_allclose(sub[0, :, :2], [[31, 15], [31, 13], [29, 15], [29, 13]])


def test_table_matches_the_camera_projection() -> None:
    s = get_sensor_preset("paper")
    table = correspondence_table(s, (8, 8), 5, 2.0)
    # Cell (1, 3): centre 26 m ahead of the rear axle, 2 m left; its ground point seen from the
    # camera 2.7 m ahead of the axle at 2.3 m height: depth 23.3 m, f = 200 / tan 50°.
    f = 200.0 / np.tan(np.radians(50.0))
    u, v = 200.0 - f * 2.0 / 23.3, 150.0 + f * 2.3 / 23.3
    assert table[1 * 8 + 3, 0] == int(v * 8 / 300) * 8 + int(u * 8 / 400)
    # Cells behind the camera (x = 2 m < 2.7 m) and far to the side are out of view.
    assert (table[56:64] == 64).all()
    assert (table[0] < 64).all()  # 14 m left at 27.3 m depth: inside the 100° field of view
    # Nothing below the camera height projects above the horizon (rows 0..3 of 8).
    assert ((table // 8)[table < 64] >= 4).all()


def test_averaging_matrices() -> None:
    table = np.array([[1, 3], [1, 1], [3, 3]])  # N = 3 cells, K = 2; index 3 = outside the image
    bev_from_image, image_from_bev = averaging_matrices(table)
    np.testing.assert_allclose(bev_from_image, [[0, 0.5, 0], [0, 1, 0], [0, 0, 0]])
    # Image cell 1 receives 1 point of BEV cell 0 and 2 of BEV cell 1; cells 0, 2 receive none.
    np.testing.assert_allclose(image_from_bev, [[0, 0, 0], [1 / 3, 2 / 3, 0], [0, 0, 0]])


def test_a_bev_feature_shows_up_where_its_points_project() -> None:
    torch.manual_seed(0)
    cfg = GeometricFusionConfig.small()
    model = GeometricFusion(cfg).eval()
    block = model.fusions[0]
    c = model.rgb_encoder.stage_channels[0]
    img = torch.zeros(1, c, 24, 32)
    lidar = torch.zeros(1, c, 32, 32)
    cell = 2 * 8 + 5  # anchor cell (2, 5): 4 × 4 feature cells of the 32 × 32 map
    lidar[0, :, 8:12, 20:24] = 1.0
    with torch.no_grad():
        out_img, _ = block(img, lidar, torch.zeros(1, 1))
        bias = block(torch.zeros_like(img), torch.zeros_like(lidar), torch.zeros(1, 1))[0]
    delta = (out_img - bias).abs().sum(1)[0]  # (24, 32) change of the image map
    changed = torch.nn.functional.adaptive_avg_pool2d(delta[None, None], (8, 8))[0, 0] > 1e-6
    hit = np.unique(block.table[cell][block.table[cell] < 64].numpy())
    assert len(hit) > 0
    expected = np.zeros(64, bool)
    expected[hit] = True
    # The bilinear upsampling spreads each anchor cell to its neighbours' borders: every target
    # cell changes, and the changes stay within one cell of the targets.
    assert changed.flatten()[torch.from_numpy(expected)].all()
    near = torch.nn.functional.max_pool2d(
        torch.from_numpy(expected).float().view(1, 1, 8, 8), 3, 1, 1
    )[0, 0]
    assert not (changed & (near == 0)).any()


def test_image_features_after_first_fusion_depend_on_lidar() -> None:
    cfg = GeometricFusionConfig.small()
    model = GeometricFusion(cfg).eval()
    obs, _ = batch(cfg, 2)
    lidar = obs["lidar_bev"].clone().requires_grad_(True)
    model.encode({**obs, "lidar_bev": lidar})[0][0].sum().backward()
    assert lidar.grad is not None and lidar.grad.abs().sum() > 0


@pytest.mark.parametrize("preset", ["paper", "small"])
def test_sizes_and_shapes(preset: str) -> None:
    cfg = GeometricFusionConfig.preset(preset)
    model = GeometricFusion(cfg).eval()
    expected = {"paper": 34_616_194, "small": 2_124_978}[preset]
    assert count_parameters(model) == expected  # the counts printed in the config docstring
    assert not any("table" in k or "_from_" in k for k in model.state_dict())  # not persistent
    obs, _ = batch(cfg, 1)
    with torch.no_grad():
        out = model(obs)
    assert out["waypoints"].shape == (1, 4, 2) and torch.isfinite(out["waypoints"]).all()


@pytest.mark.slow  # ~25 s; tests/cli/test_baselines.py trains and drives a Geometric Fusion checkpoint
def test_training_checkpoint_and_config(tmp_path) -> None:
    torch.manual_seed(0)
    cfg = GeometricFusionConfig.small()
    model = GeometricFusion(cfg).train()
    obs, labels = batch(cfg, 16, seed=2)
    loss_fn = TransFuserLoss(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(12):
        total, terms = loss_fn(model(obs), labels)
        losses.append(terms["waypoint_l1"])
        opt.zero_grad()
        total.backward()
        opt.step()
    assert losses[-1] < 0.5 * losses[0], losses
    model.eval()
    save_checkpoint(tmp_path, model, cfg)
    loaded, cfg2, _ = load_checkpoint(tmp_path)
    assert cfg2 == cfg
    with torch.no_grad():
        assert torch.equal(model(obs)["waypoints"], loaded(obs)["waypoints"])


def test_config_round_trip_and_bad_values() -> None:
    cfg = GeometricFusionConfig.small()
    assert GeometricFusionConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match="cell_samples"):
        GeometricFusionConfig(cell_samples=0)
    with pytest.raises(ValueError, match="max_height"):
        GeometricFusionConfig(max_height=-1.0)
