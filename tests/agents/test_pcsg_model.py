"""P-CSG network: output contracts, sizes, configuration, information flow and overfitting."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.pcsg import PCSG, PCSGConfig, PCSGLoss
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.envs.sensors import get_sensor_preset

SMALL_PARAMS = 2_399_040


def batch(config: PCSGConfig, b: int, seed: int = 0):
    return synthetic_batch(config.sensors, b, torch.Generator().manual_seed(seed))


def expected_shapes(config: PCSGConfig, b: int) -> dict[str, tuple[int, ...]]:
    s = get_sensor_preset(config.sensor_preset)
    shapes = {
        "waypoints": (b, 4, 2),
        "traffic_light": (b, 4),
        "stop_sign": (b, 2),
    }
    d = config.dense_stride  # the logits are made on every d-th label pixel
    if config.csg:
        shapes |= {
            "seg_front": (b, 4, -(-s.rgb_height // d), -(-s.rgb_width // d)),
            "seg_topdown": (b, 4, -(-s.bev_size // d), -(-s.bev_size // d)),
            "rgb_shared": (b, config.feature_dim),
            "lidar_shared": (b, config.feature_dim),
        }
    return shapes


@pytest.mark.parametrize("csg", [True, False])
def test_small_output_shapes(csg: bool) -> None:
    cfg = PCSGConfig.small(csg=csg)
    model = PCSG(cfg).eval()
    obs, _ = batch(cfg, 3)
    with torch.no_grad():
        out = model(obs)
    assert {k: tuple(v.shape) for k, v in out.items()} == expected_shapes(cfg, 3)
    assert all(torch.isfinite(v).all() for v in out.values())


def test_paper_preset_size_and_shapes() -> None:
    torch.manual_seed(0)
    cfg = PCSGConfig.paper()
    model = PCSG(cfg).eval()
    n = count_parameters(model)
    assert abs(n - 36e6) <= 0.1 * 36e6, n  # paper: 36 M
    assert count_parameters(model.rgb_encoder) == 21_284_672
    assert count_parameters(model.lidar_encoder) == 11_173_376
    obs, _ = batch(cfg, 1)
    assert obs["rgb"].shape == (1, 300, 400, 3) and obs["lidar_bev"].shape == (1, 2, 256, 256)
    with torch.no_grad():
        out = model(obs)
    assert {k: tuple(v.shape) for k, v in out.items()} == expected_shapes(cfg, 1)


def test_small_preset_size() -> None:
    model = PCSG(PCSGConfig.small())
    assert count_parameters(model) == SMALL_PARAMS
    assert model.rgb_encoder.depth == 34 and model.lidar_encoder.depth == 18  # same topology
    assert model.rgb_encoder.out_channels == 128 and model.lidar_encoder.in_channels == 2


def test_options_change_structure_not_contract() -> None:
    for overrides in (
        {"gru_input": "concat"},
        {"waypoint_features": "encoder"},
        {"branch_hidden": 0},
        {"seg_upsamples": 0},
    ):
        cfg = PCSGConfig.small(**overrides)
        model = PCSG(cfg).eval()
        with torch.no_grad():
            out = model(batch(cfg, 2)[0])
        assert {k: tuple(v.shape) for k, v in out.items()} == expected_shapes(cfg, 2), overrides
    assert PCSG(PCSGConfig.small(gru_input="concat")).decoder.cell.input_size == 4
    assert PCSG(PCSGConfig.small()).decoder.cell.input_size == 2  # waypoint + target point


def test_waypoints_accumulate_deltas_from_origin() -> None:
    cfg = PCSGConfig.small()
    model = PCSG(cfg).eval()
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        out = model(obs)
        # Re-run the decoder by hand: the first waypoint is the first delta from (0, 0).
        h = model.fusion(
            torch.cat(
                [
                    model.rgb_shared(model.rgb_encoder.features(_rgb(model, obs))),
                    model.rgb_unique(model.rgb_encoder.features(_rgb(model, obs))),
                    model.lidar_shared(model.lidar_encoder.features(obs["lidar_bev"])),
                    model.lidar_unique(model.lidar_encoder.features(obs["lidar_bev"])),
                    obs["measurements"] * model.measurement_mask,  # the speed only
                ],
                1,
            )
        )
        h1 = model.decoder.cell(obs["target_point"], h)  # input = (0, 0) + target
        w1 = model.decoder.output(h1)
    assert torch.allclose(out["waypoints"][:, 0], w1, atol=1e-5)


def _rgb(model: PCSG, obs) -> torch.Tensor:
    from pcsg_bench.agents.pcsg.model import normalize_rgb

    return normalize_rgb(obs["rgb"], model.rgb_mean, model.rgb_std)


def test_rgb_normalisation() -> None:
    cfg = PCSGConfig.small()
    model = PCSG(cfg)
    rgb = torch.zeros(1, 96, 128, 3, dtype=torch.uint8)
    rgb[..., 0] = 255
    x = _rgb(model, {"rgb": rgb})
    assert x.shape == (1, 3, 96, 128)
    assert x[0, 0, 0, 0].item() == pytest.approx((1.0 - 0.485) / 0.229)
    assert x[0, 1, 5, 7].item() == pytest.approx((0.0 - 0.456) / 0.224)


def test_cross_generation_information_flow() -> None:
    """Front segmentation is generated from LiDAR only, top-down from RGB only."""
    cfg = PCSGConfig.small()
    model = PCSG(cfg).train()
    obs, _ = batch(cfg, 2)
    out = model(obs)

    def grads(t: torch.Tensor) -> tuple[float, float]:
        model.zero_grad(set_to_none=True)
        t.sum().backward(retain_graph=True)

        def total(module: torch.nn.Module) -> float:
            return sum(
                0.0 if p.grad is None else p.grad.abs().sum().item() for p in module.parameters()
            )

        return total(model.rgb_encoder), total(model.lidar_encoder)

    g_rgb, g_lidar = grads(out["seg_front"])
    assert g_rgb == 0.0 and g_lidar > 0.0
    g_rgb, g_lidar = grads(out["seg_topdown"])
    assert g_rgb > 0.0 and g_lidar == 0.0
    g_rgb, g_lidar = grads(out["traffic_light"])
    assert g_rgb > 0.0 and g_lidar == 0.0
    g_rgb, g_lidar = grads(out["waypoints"])
    assert g_rgb > 0.0 and g_lidar > 0.0


def test_config_json_round_trip_and_presets() -> None:
    for cfg in (PCSGConfig.paper(), PCSGConfig.small(), PCSGConfig.small().ablation("no_csg")):
        text = json.dumps(cfg.to_dict())
        assert PCSGConfig.from_dict(json.loads(text)) == cfg
        assert PCSGConfig.from_json(cfg.to_json()) == cfg
    assert PCSGConfig.paper().rgb_hw == (300, 400) and PCSGConfig.paper().bev_hw == (256, 256)
    assert PCSGConfig.small().rgb_hw == (96, 128) and PCSGConfig.small().bev_hw == (128, 128)
    nop = PCSGConfig.paper().ablation("no_penalty")
    assert (nop.lambda_red, nop.lambda_speed, nop.lambda_stop) == (0.0, 0.0, 0.0)
    d = PCSGConfig.paper()
    assert (d.lambda_red, d.lambda_speed, d.lambda_stop) == (0.5, 0.01, 0.5)
    assert (d.w_topdown, d.w_front, d.w_light, d.w_stop, d.w_align) == (0.5, 0.5, 0.3, 0.2, 0.1)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"sensor_preset": "huge"}, "unknown sensor preset"),
        ({"rgb_depth": 50}, "rgb_depth"),
        ({"rgb_width": 0.0}, "rgb_width"),
        ({"gru_input": "product"}, "gru_input"),
        ({"w_front": -1.0}, "w_front"),
        ({"seg_class_weights": (1.0, 2.0)}, "seg_class_weights"),
        ({"num_waypoints": 3}, "red_light_weights"),
        ({"waypoint_features": "raw"}, "waypoint_features"),
    ],
)
def test_config_validation(overrides: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PCSGConfig(**overrides)


def test_config_rejects_unknown_keys_and_ablation() -> None:
    with pytest.raises(ValueError, match=r"unknown PCSGConfig fields \['colour'\]"):
        PCSGConfig.from_dict({"colour": "red"})
    with pytest.raises(ValueError, match="unknown ablation"):
        PCSGConfig.small().ablation("no_brain")


def test_input_validation() -> None:
    cfg = PCSGConfig.small()
    model = PCSG(cfg).eval()
    obs, _ = batch(cfg, 1)
    with pytest.raises(ValueError, match=r"rgb must have shape \(B, 96, 128, 3\)"):
        model({**obs, "rgb": torch.zeros(1, 300, 400, 3, dtype=torch.uint8)})
    with pytest.raises(ValueError, match="uint8"):
        model({**obs, "rgb": obs["rgb"].float()})
    with pytest.raises(KeyError, match="target_point"):
        model({k: v for k, v in obs.items() if k != "target_point"})
    with pytest.raises(ValueError, match="inconsistent batch sizes"):
        model({**obs, "measurements": torch.zeros(2, 4)})


def test_deterministic_given_seed() -> None:
    cfg = PCSGConfig.small()
    torch.manual_seed(3)
    a = PCSG(cfg).eval()
    torch.manual_seed(3)
    b = PCSG(cfg).eval()
    obs, _ = batch(cfg, 2)
    with torch.no_grad():
        assert torch.equal(a(obs)["waypoints"], b(obs)["waypoints"])


def _overfit(steps: int, frames: int, target: float | None) -> tuple[float, float]:
    torch.manual_seed(0)
    cfg = PCSGConfig.small().ablation("no_penalty")  # penalties would fight the labels
    model = PCSG(cfg).train()
    obs, labels = batch(cfg, frames, seed=1)
    loss_fn = PCSGLoss(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps, eta_min=1e-4)
    first = last = None
    for _ in range(steps):
        total, terms = loss_fn(model(obs), labels)
        first = terms["waypoint_l1"] if first is None else first
        last = terms["waypoint_l1"]
        if target is not None and last < target:
            break
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        sched.step()
    return first, last


def test_small_model_loss_drops_quickly() -> None:
    first, last = _overfit(steps=12, frames=16, target=None)
    assert last < 0.5 * first, (first, last)


@pytest.mark.slow
def test_small_model_overfits_64_frames() -> None:
    _, last = _overfit(steps=400, frames=64, target=0.05)
    assert last < 0.05


def test_replace_keeps_validation() -> None:
    with pytest.raises(ValueError, match="lambda_red"):
        dataclasses.replace(PCSGConfig.small(), lambda_red=-0.1)


@pytest.mark.parametrize("csg", [True, False])
def test_the_default_model_does_not_read_its_own_last_controls(csg: bool) -> None:
    # The paper's inputs close a loop: one braking step reads as "standing and holding".
    cfg = PCSGConfig.small(csg=csg)
    model = PCSG(cfg).eval()
    obs, _ = batch(cfg, 3)
    other = dict(obs, measurements=obs["measurements"].clone())
    other["measurements"][:, 1:] = torch.tensor([0.7, 0.0, 1.0])  # steer, throttle, brake
    faster = dict(obs, measurements=obs["measurements"].clone())
    faster["measurements"][:, 0] += 3.0
    with torch.no_grad():
        wp, wp_other, wp_faster = (model(b)["waypoints"] for b in (obs, other, faster))
    assert torch.equal(wp, wp_other)
    assert not torch.allclose(wp, wp_faster)  # the speed is still read
    paper = PCSG(dataclasses.replace(cfg, measurements="paper")).eval()
    with torch.no_grad():
        assert not torch.allclose(paper(obs)["waypoints"], paper(other)["waypoints"])


@pytest.mark.parametrize("csg", [True, False])
def test_measurements_none_reads_neither_the_speed_nor_the_controls(csg: bool) -> None:
    # The inertia problem's path: a standing model that reads its speed learns to keep standing.
    cfg = PCSGConfig.small(csg=csg, measurements="none")
    model = PCSG(cfg).eval()
    obs, _ = batch(cfg, 3)
    other = dict(obs, measurements=obs["measurements"].clone())
    other["measurements"][:] = torch.tensor([9.0, -0.7, 1.0, 0.0])
    with torch.no_grad():
        assert torch.equal(model(obs)["waypoints"], model(other)["waypoints"])
    later = dict(obs, target_point=obs["target_point"] + 2.0)
    with torch.no_grad():  # the target point is still read
        assert not torch.allclose(model(obs)["waypoints"], model(later)["waypoints"])


def test_a_config_stored_before_the_measurements_field_reads_all_four() -> None:
    stored = PCSGConfig.small().to_dict()
    del stored["measurements"]
    assert PCSGConfig.from_dict(stored).measurements == "paper"
    assert PCSGConfig.small().measurements == "speed"
    with pytest.raises(ValueError, match="measurements"):
        PCSGConfig.small(measurements="controls")
