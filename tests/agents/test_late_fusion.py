"""LateFusion baseline: structure, outputs, loss with and without penalties, training."""

from __future__ import annotations

import json

import pytest
import torch

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.late_fusion import LateFusion, LateFusionConfig, LateFusionLoss
from pcsg_bench.agents.pcsg.penalties import compute_penalties
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch


def batch(cfg: LateFusionConfig, b: int, seed: int = 0):
    return synthetic_batch(cfg.sensors, b, torch.Generator().manual_seed(seed))


def test_paper_structure_and_size() -> None:
    model = LateFusion(LateFusionConfig.paper())
    assert count_parameters(model.rgb_encoder) == 21_284_672  # ResNet-34
    assert count_parameters(model.lidar_encoder) == 11_173_376  # ResNet-18, 2 planes
    linears = [m for m in model.join if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(512, 256), (256, 128), (128, 64)]
    assert model.decoder.cell.input_size == 4  # [waypoint, goal] concatenated
    assert model.decoder.cell.hidden_size == 64
    assert model.measurement_embedding is None


@pytest.mark.parametrize("use_measurements", [False, True])
def test_small_outputs_only_waypoints(use_measurements: bool) -> None:
    cfg = LateFusionConfig.small(use_measurements=use_measurements)
    model = LateFusion(cfg).eval()
    obs, _ = batch(cfg, 3)
    with torch.no_grad():
        out = model(obs)
    assert set(out) == {"waypoints"} and out["waypoints"].shape == (3, 4, 2)
    with torch.no_grad():
        changed = model({**obs, "measurements": obs["measurements"] + 1.0})["waypoints"]
    assert torch.equal(changed, out["waypoints"]) != use_measurements


def test_features_are_summed() -> None:
    cfg = LateFusionConfig.small()
    model = LateFusion(cfg).eval()
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        captured: dict[str, torch.Tensor] = {}

        def hook(module, inputs, output) -> None:
            captured["in"] = inputs[0]

        model.join.register_forward_hook(hook)
        model(obs)
        from pcsg_bench.agents.pcsg.model import normalize_rgb

        rgb = normalize_rgb(obs["rgb"], model.rgb_mean, model.rgb_std)
        expected = model.rgb_encoder.features(rgb) + model.lidar_encoder.features(obs["lidar_bev"])
    assert torch.allclose(captured["in"], expected, atol=1e-5)


def test_loss_pure_imitation_and_with_penalties() -> None:
    cfg = LateFusionConfig.small()
    model = LateFusion(cfg).train()
    obs, labels = batch(cfg, 4)
    out = model(obs)
    total, terms = LateFusionLoss(cfg)(out, labels)
    l1 = (out["waypoints"] - labels["waypoints"]).abs().mean()
    assert total.item() == pytest.approx(l1.item(), rel=1e-6)  # λ = 0 by default
    assert {"waypoint_l1", "penalty_red_light", "penalty_stop_sign", "penalty_speed"} <= set(terms)
    _, terms2 = LateFusionLoss(cfg)(out, {"waypoints": labels["waypoints"]})
    assert set(terms2) == {"waypoint_l1", "total"}
    pen_cfg = LateFusionConfig.small(lambda_red=0.5, lambda_speed=0.01, lambda_stop=0.5)
    total_p, _ = LateFusionLoss(pen_cfg)(out, labels)
    pens = compute_penalties(out["waypoints"], labels, pen_cfg.penalty)
    expected = l1 + 0.5 * pens["red_light"] + 0.01 * pens["speed"] + 0.5 * pens["stop_sign"]
    assert total_p.item() == pytest.approx(expected.item(), rel=1e-5)
    with pytest.raises(KeyError, match="penalties are on"):
        LateFusionLoss(pen_cfg)(out, {"waypoints": labels["waypoints"]})


def test_training_reduces_loss() -> None:
    torch.manual_seed(0)
    cfg = LateFusionConfig.small()
    model = LateFusion(cfg).train()
    obs, labels = batch(cfg, 16, seed=2)
    loss_fn = LateFusionLoss(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(12):
        total, terms = loss_fn(model(obs), labels)
        losses.append(terms["waypoint_l1"])
        opt.zero_grad()
        total.backward()
        opt.step()
    assert losses[-1] < 0.5 * losses[0], losses


def test_config_round_trip_and_validation() -> None:
    for cfg in (LateFusionConfig.paper(), LateFusionConfig.small(lambda_red=0.5)):
        assert LateFusionConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match="width"):
        LateFusionConfig(width=-1.0)
    with pytest.raises(ValueError, match="unknown LateFusionConfig fields"):
        LateFusionConfig.from_dict({"csg": True})
    with pytest.raises(ValueError, match="lambda_stop"):
        LateFusionConfig(lambda_stop=-1.0)
