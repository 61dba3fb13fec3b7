"""TransFuser: structure and size, output shapes, the fusion wiring, loss, checkpoints."""

from __future__ import annotations

import json

import pytest
import torch

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.checkpoint import load_checkpoint, save_checkpoint
from pcsg_bench.agents.late_fusion import LateFusion, LateFusionConfig
from pcsg_bench.agents.model_kinds import get_model_kind
from pcsg_bench.agents.pcsg.model import normalize_rgb
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.transfuser import TransFuser, TransFuserConfig, TransFuserLoss

#: The CVPR 2021 paper's TransFuser size [parameters].
PAPER_PARAMS = 66e6


def batch(cfg, b: int, seed: int = 0):
    return synthetic_batch(cfg.sensors, b, torch.Generator().manual_seed(seed))


def test_paper_size_and_shapes() -> None:
    torch.manual_seed(0)
    cfg = TransFuserConfig.paper()
    model = TransFuser(cfg).eval()
    n = count_parameters(model)
    assert n == 66_294_018  # the count printed in the config docstring
    assert abs(n - PAPER_PARAMS) <= 0.15 * PAPER_PARAMS
    assert count_parameters(model.rgb_encoder) == 21_284_672  # ResNet-34
    assert count_parameters(model.lidar_encoder) == 11_173_376  # ResNet-18, 2 planes
    gpt = model.fusions[3].transformer
    assert len(gpt.blocks) == 8 and gpt.blocks[0].attn.num_heads == 4
    assert gpt.pos_emb.shape == (1, 128, 512)  # 64 image + 64 LiDAR tokens
    assert model.decoder.cell.input_size == 4  # [waypoint, target] concatenated
    obs, _ = batch(cfg, 1)
    with torch.no_grad():
        out = model(obs)
    assert set(out) == {"waypoints"} and out["waypoints"].shape == (1, 4, 2)


def test_small_size_and_shapes() -> None:
    cfg = TransFuserConfig.small()
    model = TransFuser(cfg).eval()
    assert count_parameters(model) == 2_335_426
    obs, _ = batch(cfg, 3)
    with torch.no_grad():
        img_maps, lidar_maps = model.encode(obs)
        out = model(obs)
    assert out["waypoints"].shape == (3, 4, 2) and torch.isfinite(out["waypoints"]).all()
    assert [m.shape[1] for m in img_maps] == [16, 32, 64, 128]
    assert [tuple(m.shape[-2:]) for m in lidar_maps] == [(32, 32), (16, 16), (8, 8), (4, 4)]
    with torch.no_grad():  # the velocity embedding makes the speed matter
        faster = model({**obs, "measurements": obs["measurements"] + 3.0})["waypoints"]
    assert not torch.equal(faster, out["waypoints"])


def _lidar_grad_of_first_image_stage(model, obs) -> torch.Tensor:
    lidar = obs["lidar_bev"].clone().requires_grad_(True)
    obs = {**obs, "lidar_bev": lidar}
    if isinstance(model, LateFusion):
        rgb = normalize_rgb(obs["rgb"], model.rgb_mean, model.rgb_std)
        img = model.rgb_encoder.layer1(model.rgb_encoder.stem(rgb))
        model.lidar_encoder.features(lidar)  # the LiDAR branch runs, but apart
    else:
        img = model.encode(obs)[0][0]
    img.sum().backward()
    return torch.zeros_like(lidar) if lidar.grad is None else lidar.grad


def test_image_features_after_first_fusion_depend_on_lidar() -> None:
    torch.manual_seed(0)
    cfg = TransFuserConfig.small(dropout=0.0)
    obs, _ = batch(cfg, 2)
    grad = _lidar_grad_of_first_image_stage(TransFuser(cfg).eval(), obs)
    assert grad.abs().sum() > 0
    late = LateFusion(LateFusionConfig.small()).eval()
    assert _lidar_grad_of_first_image_stage(late, obs).abs().sum() == 0


def test_loss_is_late_fusions_and_training_reduces_it() -> None:
    torch.manual_seed(0)
    cfg = TransFuserConfig.small()
    model = TransFuser(cfg).train()
    obs, labels = batch(cfg, 8, seed=2)
    loss_fn = TransFuserLoss(cfg)
    total, terms = loss_fn(model(obs), labels)
    assert {"waypoint_l1", "penalty_red_light", "total"} <= set(terms)
    assert total.item() == pytest.approx(terms["waypoint_l1"], rel=1e-5)  # λ = 0 by default
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(12):
        total, terms = loss_fn(model(obs), labels)
        assert all(torch.isfinite(torch.tensor(v)) for v in terms.values())
        losses.append(terms["waypoint_l1"])
        opt.zero_grad()
        total.backward()
        opt.step()
    assert losses[-1] < 0.5 * losses[0], losses
    pen = TransFuserConfig.small(lambda_red=0.5)
    with pytest.raises(KeyError, match="penalties are on"):
        TransFuserLoss(pen)(model(obs), {"waypoints": labels["waypoints"]})


def test_checkpoint_round_trip_is_exact(tmp_path) -> None:
    torch.manual_seed(0)
    cfg = TransFuserConfig.small(lambda_red=0.3)
    model = TransFuser(cfg).eval()
    save_checkpoint(tmp_path, model, cfg, {"epoch": 1})
    loaded, cfg2, meta = load_checkpoint(tmp_path)
    assert isinstance(loaded, TransFuser) and cfg2 == cfg and meta == {"epoch": 1}
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        assert torch.equal(model(obs)["waypoints"], loaded(obs)["waypoints"])
    assert get_model_kind("transfuser").model_cls is TransFuser


def test_config_round_trip_and_validation() -> None:
    for cfg in (TransFuserConfig.paper(), TransFuserConfig.small(lambda_red=0.5)):
        assert TransFuserConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match="n_heads"):
        TransFuserConfig(n_heads=3)
    with pytest.raises(ValueError, match="anchors"):
        TransFuserConfig(anchors=(8,))
    with pytest.raises(ValueError, match="dropout"):
        TransFuserConfig(dropout=1.0)
    with pytest.raises(ValueError, match="lambda_stop"):
        TransFuserConfig(lambda_stop=-1.0)
