"""InterFuser network: shapes, sizes, fusion wiring, checkpoints, loss, synthetic labels."""

from __future__ import annotations

import json

import pytest
import torch

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.checkpoint import load_checkpoint, save_checkpoint
from pcsg_bench.agents.interfuser import InterFuser, InterFuserConfig, InterFuserLoss
from pcsg_bench.agents.model_config import BASE_LABELS
from pcsg_bench.agents.model_kinds import get_model_kind
from pcsg_bench.agents.pcsg.model import normalize_rgb
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch

PAPER_PARAMS = 50_442_385
SMALL_PARAMS = 1_587_510


def batch(cfg: InterFuserConfig, b: int, seed: int = 0):
    return synthetic_batch(cfg.sensors, b, torch.Generator().manual_seed(seed), extra_labels=True)


def expected_shapes(b: int) -> dict[str, tuple[int, ...]]:
    return {
        "waypoints": (b, 4, 2),
        "density_map": (b, 20, 20, 7),
        "traffic_light": (b, 4),
        "stop_sign": (b, 2),
        "is_junction": (b, 2),
    }


@pytest.fixture(scope="module")
def paper_model() -> InterFuser:
    torch.manual_seed(0)
    return InterFuser(InterFuserConfig.paper()).eval()


def test_paper_size_shapes_and_tokens(paper_model: InterFuser) -> None:
    n = count_parameters(paper_model)
    assert n == PAPER_PARAMS
    assert abs(n - 53e6) / 53e6 < 0.15  # the paper's 53 M
    assert count_parameters(paper_model.rgb_backbone) == 21_284_672  # ResNet-34
    assert count_parameters(paper_model.lidar_backbone) == 11_173_376  # ResNet-18, 2 planes
    assert len(paper_model.encoder.layers) == 6 and len(paper_model.decoder.layers) == 6
    layer = paper_model.encoder.layers[0]
    assert layer.self_attn.num_heads == 8 and layer.linear1.out_features == 2048
    assert paper_model.decoder.layers[0].self_attn.embed_dim == 256
    # Tokens: 10×13 front, 5×7 focus (the central 150×200 crop), 8×8 LiDAR.
    assert paper_model.front_pos.shape == (1, 130, 256)
    assert paper_model.focus_pos.shape == (1, 35, 256) and paper_model.focus == (75, 100, 150, 200)
    assert paper_model.lidar_pos.shape == (1, 64, 256)
    obs, _ = batch(paper_model.config, 1)
    with torch.no_grad():
        out = paper_model(obs)
    assert {k: tuple(v.shape) for k, v in out.items()} == expected_shapes(1)


def test_small_size_and_shapes() -> None:
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).eval()
    assert count_parameters(model) == SMALL_PARAMS
    obs, _ = batch(cfg, 3)
    with torch.no_grad():
        out = model(obs)
    assert {k: tuple(v.shape) for k, v in out.items()} == expected_shapes(3)
    assert all(torch.isfinite(v).all() for v in out.values())


def test_density_blocks_map_to_their_cells() -> None:
    """With stride 2, query (i, j) predicts cells (2i + di, 2j + dj)."""
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).eval()
    captured: dict[str, torch.Tensor] = {}
    model.density_head.register_forward_hook(lambda m, i, o: captured.update(raw=o))
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        density = model(obs)["density_map"]
    raw = captured["raw"].view(2, 10, 10, 2, 2, 7)
    for r, c in [(0, 0), (0, 1), (1, 0), (7, 12), (19, 19)]:
        assert torch.equal(density[:, r, c], raw[:, r // 2, c // 2, r % 2, c % 2])


def test_waypoints_depend_on_camera_and_lidar() -> None:
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).eval()
    obs, _ = batch(cfg, 2)
    rgb = normalize_rgb(obs["rgb"], model.rgb_mean, model.rgb_std).requires_grad_(True)
    lidar = obs["lidar_bev"].clone().requires_grad_(True)
    out = model.forward_features(rgb, lidar, obs["measurements"], obs["target_point"])
    out["waypoints"].sum().backward()
    assert rgb.grad.abs().sum() > 0 and lidar.grad.abs().sum() > 0
    # The focus crop feeds the network too: the centre gets gradient from both views.
    top, left, h, w = model.focus
    assert rgb.grad[:, :, top : top + h, left : left + w].abs().sum() > 0
    assert rgb.grad[:, :, :top].abs().sum() > 0


def test_measurements_only_with_their_token() -> None:
    obs, _ = batch(InterFuserConfig.small(), 2)
    for use in (False, True):
        model = InterFuser(InterFuserConfig.small(use_measurements=use)).eval()
        with torch.no_grad():
            a = model(obs)["waypoints"]
            b = model({**obs, "measurements": obs["measurements"] + 1.0})["waypoints"]
        assert torch.equal(a, b) != use


def test_checkpoint_round_trip_is_exact(tmp_path) -> None:
    torch.manual_seed(3)
    cfg = InterFuserConfig.small(lambda_red=0.5)
    model = InterFuser(cfg).eval()
    save_checkpoint(tmp_path / "ckpt", model, cfg, {"epoch": 1})
    loaded, loaded_cfg, meta = load_checkpoint(tmp_path / "ckpt")
    assert loaded_cfg == cfg and meta == {"epoch": 1} and isinstance(loaded, InterFuser)
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        a, b = model(obs), loaded(obs)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_loss_terms_and_weights() -> None:
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).train()
    obs, labels = batch(cfg, 4)
    out = model(obs)
    total, terms = InterFuserLoss(cfg)(out, labels)
    assert torch.isfinite(total)
    assert set(terms) >= {
        "waypoint_l1",
        "occupancy",
        "attributes",
        "traffic_light",
        "stop_sign",
        "is_junction",
        "penalty_red_light",
        "total",
    }
    expected = (
        0.4 * terms["waypoint_l1"]
        + 0.4 * (terms["occupancy"] + terms["attributes"])
        + 0.2 * (terms["traffic_light"] + terms["stop_sign"] + terms["is_junction"])
    )
    assert terms["total"] == pytest.approx(expected, rel=1e-5)  # λ = 0: no penalty added
    with pytest.raises(KeyError, match="density_map"):
        InterFuserLoss(cfg)(out, {k: v for k, v in labels.items() if k != "density_map"})


def test_attribute_loss_reads_only_occupied_cells() -> None:
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).train()
    obs, labels = batch(cfg, 4)
    out = model(obs)
    empty = {**labels, "density_map": torch.zeros_like(labels["density_map"])}
    _, terms = InterFuserLoss(cfg)(out, empty)
    assert terms["attributes"] == 0.0


def test_training_reduces_loss() -> None:
    torch.manual_seed(0)
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).train()
    obs, labels = batch(cfg, 8, seed=2)
    loss_fn = InterFuserLoss(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(10):
        total, terms = loss_fn(model(obs), labels)
        losses.append(terms["total"])
        opt.zero_grad()
        total.backward()
        opt.step()
    assert all(torch.isfinite(torch.tensor(losses)))
    assert losses[-1] < 0.7 * losses[0], losses


@pytest.mark.slow
def test_overfits_64_frames() -> None:
    torch.manual_seed(0)
    cfg = InterFuserConfig.small()
    model = InterFuser(cfg).train()
    obs, labels = batch(cfg, 64, seed=5)
    loss_fn = InterFuserLoss(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3)
    for _ in range(150):
        total, terms = loss_fn(model(obs), labels)
        opt.zero_grad()
        total.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        out = model(obs)
    _, terms = loss_fn(out, labels)
    assert terms["waypoint_l1"] < 0.3, terms
    light_ok = (out["traffic_light"].argmax(1) == labels["traffic_light"]).float().mean()
    occupied = (out["density_map"][..., 0] > 0) == (labels["density_map"][..., 0] > 0.5)
    assert light_ok > 0.9 and occupied.float().mean() > 0.97, (light_ok, terms)


def test_config_round_trip_validation_and_labels() -> None:
    for cfg in (InterFuserConfig.paper(), InterFuserConfig.small(lambda_stop=0.5)):
        assert InterFuserConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
        assert cfg.label_features() == (*BASE_LABELS, "density_map", "is_junction")
    for bad, match in [
        ({"d_model": 66}, "divisible"),
        ({"num_heads": 3}, "divisible"),
        ({"density_query_stride": 3}, "density_query_stride"),
        ({"focus_fraction": 1.5}, "focus_fraction"),
        ({"dropout": 1.0}, "dropout"),
        ({"rgb_depth": 50}, "rgb_depth"),
        ({"w_density": -1.0}, "w_density"),
    ]:
        with pytest.raises(ValueError, match=match):
            InterFuserConfig(**bad)
    kind = get_model_kind("interfuser")
    assert kind.config_cls is InterFuserConfig and kind.has_heads and not kind.has_csg


def test_synthetic_density_labels_follow_the_contract() -> None:
    g = lambda: torch.Generator().manual_seed(11)  # noqa: E731
    obs_a, lab_a = synthetic_batch("small", 8, g())
    obs_b, lab_b = synthetic_batch("small", 8, g(), extra_labels=True)
    assert "density_map" not in lab_a and set(lab_b) - set(lab_a) == {
        "depth",
        "boxes",
        "density_map",
        "is_junction",
    }
    assert all(torch.equal(obs_a[k], obs_b[k]) for k in obs_a)
    assert all(
        torch.equal(
            lab_a[k],
            lab_b[k],
        )
        for k in lab_a
        if k != "stop_line"
    )
    assert torch.equal(lab_a["stop_line"].isnan(), lab_b["stop_line"].isnan())
    d, junction = lab_b["density_map"], lab_b["is_junction"]
    assert d.shape == (8, 20, 20, 7) and d.dtype == torch.float32
    assert junction.shape == (8,) and junction.dtype == torch.uint8
    occupied = d[..., 0] > 0.5
    assert occupied.any() and torch.equal(d[~occupied], torch.zeros_like(d[~occupied]))
    assert d[occupied][:, 1:3].abs().max() <= 0.5  # the centre lies in its own cell
    # The map is made of the same objects as the boxes: each occupied cell's object is a box.
    boxes = lab_b["boxes"]
    for i, r, c in torch.nonzero(occupied).tolist():
        x, y = 20 - (r + 0.5) + float(d[i, r, c, 1]), 10 - (c + 0.5) + float(d[i, r, c, 2])
        present = boxes[i][~boxes[i, :, 0].isnan()]
        assert torch.isclose(present[:, :2], torch.tensor([x, y]), atol=1e-4).all(1).any()
