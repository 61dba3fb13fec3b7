"""P-CSG loss: terms per switch, exact weighting, label handling."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from pcsg_bench.agents.pcsg import PCSG, PCSGConfig, PCSGLoss
from pcsg_bench.agents.pcsg.loss import waypoint_l1_loss
from pcsg_bench.agents.pcsg.penalties import compute_penalties
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch

SEG_ALIGN = {"seg_front", "seg_topdown", "align"}
ALWAYS = {
    "waypoint_l1",
    "traffic_light",
    "stop_sign",
    "penalty_red_light",
    "penalty_stop_sign",
    "penalty_speed",
    "total",
}


def run(cfg: PCSGConfig, b: int = 4, seed: int = 0):
    torch.manual_seed(seed)
    model = PCSG(cfg).train()
    obs, labels = synthetic_batch(cfg.sensors, b, torch.Generator().manual_seed(seed))
    out = model(obs)
    total, terms = PCSGLoss(cfg)(out, labels)
    return model, out, labels, total, terms


def test_terms_with_csg_and_exact_total() -> None:
    cfg = PCSGConfig.small()
    _, out, labels, total, terms = run(cfg)
    assert set(terms) == ALWAYS | SEG_ALIGN
    w = torch.tensor(cfg.seg_class_weights)
    assert cfg.dense_stride == 4  # small: the labels are read on every 4th pixel of each axis
    front_labels = labels["seg_front"][:, ::4, ::4].long()
    front = F.cross_entropy(out["seg_front"], front_labels, weight=w)
    top = F.cross_entropy(out["seg_topdown"], labels["seg_topdown"][:, ::4, ::4].long(), weight=w)
    light = F.cross_entropy(out["traffic_light"], labels["traffic_light"])
    stop = F.cross_entropy(out["stop_sign"], labels["stop_sign"])
    align = ((out["rgb_shared"] - out["lidar_shared"]) ** 2).mean()
    l1 = (out["waypoints"] - labels["waypoints"]).abs().mean()
    pens = compute_penalties(out["waypoints"], labels, cfg.penalty)
    expected = (
        l1
        + 0.5 * front
        + 0.5 * top
        + 0.3 * light
        + 0.2 * stop
        + 0.1 * align
        + 0.5 * pens["red_light"]
        + 0.01 * pens["speed"]
        + 0.5 * pens["stop_sign"]
    )
    assert total.item() == pytest.approx(expected.item(), rel=1e-5)
    assert terms["total"] == pytest.approx(total.item())
    assert terms["seg_front"] == pytest.approx(front.item(), rel=1e-6)
    assert terms["penalty_stop_sign"] == pytest.approx(pens["stop_sign"].item(), rel=1e-6)
    assert terms["waypoint_l1"] == pytest.approx(l1.item(), rel=1e-6)
    total.backward()  # differentiable end to end


def test_no_csg_has_no_seg_or_align_terms() -> None:
    _, _, _, _, terms = run(PCSGConfig.small().ablation("no_csg"))
    assert set(terms) == ALWAYS


def test_no_penalty_excludes_penalties_from_total() -> None:
    cfg = PCSGConfig.small().ablation("no_penalty")
    _, out, labels, total, terms = run(cfg)
    # Penalties are still reported, but the total is the imitation + auxiliary loss only.
    assert set(terms) == ALWAYS | SEG_ALIGN
    aux = sum(
        wt * terms[k]
        for k, wt in [
            ("waypoint_l1", 1.0),
            ("seg_front", 0.5),
            ("seg_topdown", 0.5),
            ("traffic_light", 0.3),
            ("stop_sign", 0.2),
            ("align", 0.1),
        ]
    )
    assert total.item() == pytest.approx(aux, rel=1e-5)
    pens = compute_penalties(out["waypoints"].detach(), labels, cfg.penalty)
    for name, value in pens.items():
        assert terms[f"penalty_{name}"] == pytest.approx(value.item(), rel=1e-6)


def test_waypoint_reductions() -> None:
    pred = torch.zeros(2, 4, 2)
    tgt = torch.ones(2, 4, 2)
    assert waypoint_l1_loss(pred, tgt, "mean").item() == pytest.approx(1.0)
    assert waypoint_l1_loss(pred, tgt, "sum").item() == pytest.approx(8.0)  # paper Σ_t ‖·‖₁
    with pytest.raises(ValueError, match="shape"):
        waypoint_l1_loss(pred, torch.ones(2, 3, 2))


def test_weights_are_configurable() -> None:
    base = run(PCSGConfig.small(w_front=0.0, w_topdown=0.0, w_align=0.0, w_light=0.0, w_stop=0.0))
    _, _, _, total, terms = base
    pen = 0.5 * terms["penalty_red_light"] + 0.01 * terms["penalty_speed"]
    pen += 0.5 * terms["penalty_stop_sign"]
    assert total.item() == pytest.approx(terms["waypoint_l1"] + pen, rel=1e-5)


def test_red_light_stop_target_replaces_violating_targets() -> None:
    outputs = {
        "waypoints": torch.zeros(2, 4, 2),
        "traffic_light": torch.zeros(2, 4),
        "stop_sign": torch.zeros(2, 2),
    }
    cfg = PCSGConfig.small(red_light_stop_target=True, csg=False).ablation("no_penalty")
    crossing = torch.tensor([[2.0, 0.0], [4.0, 0.0], [6.0, 0.0], [8.0, 0.0]])
    labels = {
        "waypoints": torch.stack([crossing, crossing]),
        "traffic_light": torch.tensor([0, 2]),  # red (expert runs it) / green
        "stop_sign": torch.tensor([0, 0]),
        "stop_line": torch.tensor([[[5.0, -2.0], [5.0, 2.0]]] * 2),
    }
    _, terms = PCSGLoss(cfg)(outputs, labels)
    # Frame 0's target becomes "stand still" (= the zero prediction); frame 1 keeps it (mean 2.5).
    assert terms["waypoint_l1"] == pytest.approx((0.0 + 2.5) / 2)
    _, plain = PCSGLoss(PCSGConfig.small(csg=False).ablation("no_penalty"))(outputs, labels)
    assert plain["waypoint_l1"] == pytest.approx(2.5)


def test_label_errors_and_numpy_labels() -> None:
    cfg = PCSGConfig.small()
    _, out, labels, total, _ = run(cfg, b=2)
    np_labels = {k: v.numpy() for k, v in labels.items()}
    total_np, _ = PCSGLoss(cfg)(out, np_labels)
    assert total_np.item() == pytest.approx(total.item())
    with pytest.raises(KeyError, match="seg_topdown"):
        PCSGLoss(cfg)(out, {k: v for k, v in labels.items() if k != "seg_topdown"})
    bad = {**labels, "seg_front": torch.zeros(2, 10, 10, dtype=torch.uint8)}
    with pytest.raises(ValueError, match="seg_front"):
        PCSGLoss(cfg)(out, bad)


def test_no_stop_line_frames_are_finite() -> None:
    cfg = PCSGConfig.small(csg=False)
    outputs = {
        "waypoints": torch.randn(3, 4, 2, requires_grad=True),
        "traffic_light": torch.zeros(3, 4),
        "stop_sign": torch.zeros(3, 2),
    }
    labels = {
        "waypoints": torch.zeros(3, 4, 2),
        "traffic_light": torch.tensor([0, 0, 0]),
        "stop_sign": torch.tensor([0, 0, 0]),
        "stop_line": torch.full((3, 2, 2), math.nan),
    }
    total, terms = PCSGLoss(cfg)(outputs, labels)
    total.backward()
    assert terms["penalty_red_light"] == 0.0
    assert torch.isfinite(outputs["waypoints"].grad).all()
