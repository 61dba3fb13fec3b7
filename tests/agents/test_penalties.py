"""Known-answer tests of the P-CSG penalties, their gradients and their configuration."""

from __future__ import annotations

import math

import pytest
import torch

from pcsg_bench.agents.pcsg.penalties import (
    PenaltyConfig,
    compute_penalties,
    desired_speed,
    heading_change,
    red_light_penalty,
    speed_penalty,
    stop_line_distance,
    stop_sign_penalty,
)

NAN_LINE = [[math.nan, math.nan], [math.nan, math.nan]]


def wp(*points: tuple[float, float]) -> torch.Tensor:
    return torch.tensor([points], dtype=torch.float32)


def line(*rows) -> torch.Tensor:
    return torch.tensor([rows], dtype=torch.float32)


def sgd_step_reduces(fn, waypoints: torch.Tensor, lr: float = 0.1) -> tuple[float, float]:
    w = waypoints.clone().requires_grad_(True)
    before = fn(w)
    before.backward()
    assert torch.isfinite(w.grad).all()
    opt = torch.optim.SGD([w], lr=lr)
    opt.step()
    return float(before.detach()), float(fn(w).detach())


def test_desired_speed_uses_first_two_predicted_waypoints() -> None:
    w = wp((1.0, 0.0), (3.0, 0.0), (9.0, 0.0), (20.0, 0.0))
    assert desired_speed(w).item() == pytest.approx(4.0)  # ‖(3,0) − (1,0)‖ / 0.5 s
    assert desired_speed(w, dt=0.25).item() == pytest.approx(8.0)


STRAIGHT = wp((2.0, 0.0), (4.0, 0.0), (6.0, 0.0), (8.0, 0.0))
LINE_X5 = line([5.0, -2.0], [5.0, 2.0])
RED = torch.tensor([0])


def test_red_light_known_answer_uniform_weights() -> None:
    # d = (−3, −1, 1, 3) → max(0, d) = (0, 0, 1, 3); c = 0.25 each → 1.0.
    d, valid = stop_line_distance(STRAIGHT, LINE_X5)
    assert valid.tolist() == [True]
    assert d[0].tolist() == pytest.approx([-3.0, -1.0, 1.0, 3.0])
    assert red_light_penalty(STRAIGHT, RED, LINE_X5).item() == pytest.approx(1.0)
    # Endpoint order does not matter: the normal is oriented away from the ego origin.
    flipped = line([5.0, 2.0], [5.0, -2.0])
    assert red_light_penalty(STRAIGHT, RED, flipped).item() == pytest.approx(1.0)


def test_red_light_release_options() -> None:
    rel = (0.4, 0.3, 0.2, 0.1)
    assert red_light_penalty(STRAIGHT, RED, LINE_X5, weights=rel).item() == pytest.approx(0.5)
    assert red_light_penalty(STRAIGHT, RED, LINE_X5, squared=True).item() == pytest.approx(2.5)
    assert red_light_penalty(STRAIGHT, RED, LINE_X5, max_distance=2.0).item() == pytest.approx(
        (1 + 2) / 4
    )
    # Bumper offset 2 m: d = (−1, 1, 3, 5) → (0 + 1 + 3 + 5) / 4.
    assert red_light_penalty(STRAIGHT, RED, LINE_X5, offset=2.0).item() == pytest.approx(2.25)
    # Un-normalised weights are normalised to sum 1.
    assert red_light_penalty(STRAIGHT, RED, LINE_X5, weights=(1, 1, 1, 1)).item() == pytest.approx(
        1.0
    )


def test_red_light_only_red_counts_by_default() -> None:
    for state in (1, 2, 3):
        assert red_light_penalty(STRAIGHT, torch.tensor([state]), LINE_X5).item() == 0.0
    yellow = torch.tensor([1])
    assert red_light_penalty(
        STRAIGHT, yellow, LINE_X5, penalised_states=(0, 1)
    ).item() == pytest.approx(1.0)


def test_red_light_zero_behind_line_and_without_line() -> None:
    behind = wp((1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.9, 0.0))
    assert red_light_penalty(behind, RED, LINE_X5).item() == 0.0
    # A line behind the ego: its far side is behind, so waypoints ahead are not past it.
    assert red_light_penalty(STRAIGHT, RED, line([-5.0, -2.0], [-5.0, 2.0])).item() == 0.0
    w = STRAIGHT.clone().requires_grad_(True)
    p = red_light_penalty(w, RED, line(*NAN_LINE))
    assert p.item() == 0.0
    p.backward()
    assert torch.equal(w.grad, torch.zeros_like(w))  # finite, zero (no NaN leaking)


def test_red_light_slanted_line_and_batch_mean() -> None:
    # Line through (4, 0) and (6, 2): unit normal (1, −1)/√2 points away from the origin.
    slanted = line([4.0, 0.0], [6.0, 2.0])
    w = wp((6.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    d, _ = stop_line_distance(w, slanted)
    assert d[0, 0].item() == pytest.approx(math.sqrt(2.0))
    assert d[0, 1].item() == pytest.approx(-4.0 / math.sqrt(2.0))
    two = torch.cat([STRAIGHT, STRAIGHT])
    lines = torch.cat([LINE_X5, LINE_X5])
    lights = torch.tensor([0, 2])
    assert red_light_penalty(two, lights, lines).item() == pytest.approx(0.5)
    assert red_light_penalty(two, lights, lines, reduction="none").tolist() == pytest.approx(
        [1.0, 0.0]
    )


def test_red_light_gradient_step_reduces_penalty() -> None:
    before, after = sgd_step_reduces(lambda w: red_light_penalty(w, RED, LINE_X5), STRAIGHT)
    assert before == pytest.approx(1.0)
    assert after < before
    # ∂P/∂w_i = c_i·n for the two waypoints past the line: each moves 0.1·0.25 m back.
    assert after == pytest.approx(1.0 - 2 * 0.25 * (0.1 * 0.25))


def test_red_light_bad_shapes() -> None:
    with pytest.raises(ValueError, match="stop_line"):
        red_light_penalty(STRAIGHT, RED, torch.zeros(1, 2))
    with pytest.raises(ValueError, match="one entry per waypoint"):
        red_light_penalty(STRAIGHT, RED, LINE_X5, weights=(0.5, 0.5))


def test_stop_sign_known_answers() -> None:
    fast = wp((1.0, 0.0), (2.5, 0.0), (4.0, 0.0), (5.5, 0.0))  # v = 3 m/s
    slow = wp((0.2, 0.0), (0.6, 0.0), (1.0, 0.0), (1.4, 0.0))  # v = 0.8 m/s
    zone, free = torch.tensor([1]), torch.tensor([0])
    assert stop_sign_penalty(fast, zone).item() == pytest.approx(2.0)  # 3 − ε
    assert stop_sign_penalty(fast, free).item() == 0.0
    assert stop_sign_penalty(slow, zone).item() == 0.0
    assert stop_sign_penalty(fast, zone, eps=1.5).item() == pytest.approx(1.5)
    before, after = sgd_step_reduces(lambda w: stop_sign_penalty(w, zone), fast)
    assert before == pytest.approx(2.0) and after < before


def test_heading_change_definitions() -> None:
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    w = wp((2.0, 0.0), (2.0 + 4 * c, 4 * s), (8.0, 3.0), (8.0, 7.0))
    assert heading_change(w).item() == pytest.approx(math.radians(30), abs=1e-6)
    assert heading_change(w, span="horizon").item() == pytest.approx(math.pi / 2, abs=1e-6)


def test_speed_penalty_known_answers() -> None:
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    left = wp((2.0, 0.0), (2.0 + 4 * c, 4 * s), (9.0, 4.0), (12.0, 6.0))  # v = 8 m/s, 30°
    right = left * torch.tensor([1.0, -1.0])
    assert speed_penalty(left).item() == pytest.approx(0.5 * (8.0 - 3.0), rel=1e-5)
    assert speed_penalty(right).item() == pytest.approx(2.5, rel=1e-5)  # |sin|: both turns
    straight = wp((4.0, 0.0), (8.0, 0.0), (12.0, 0.0), (16.0, 0.0))
    assert speed_penalty(straight).item() == 0.0
    slow_turn = wp((1.0, 0.0), (1.0 + c, s), (2.5, 1.0), (3.0, 1.5))  # v = 2 m/s < v_lb
    assert speed_penalty(slow_turn).item() == 0.0
    # Heading from other (label) waypoints: straight labels → no penalty.
    assert speed_penalty(left, heading_waypoints=straight).item() == 0.0


def test_speed_penalty_gradient_slows_without_straightening() -> None:
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    left = wp((2.0, 0.0), (2.0 + 4 * c, 4 * s), (9.0, 4.0), (12.0, 6.0))
    w = left.clone().requires_grad_(True)
    speed_penalty(w).backward()
    seg = left[0, 1] - left[0, 0]
    g1 = w.grad[0, 1]
    # ∂/∂w1 of |sin θ|·(‖w1 − w0‖/dt − v_lb) with θ held fixed is along the segment.
    cross = seg[0] * g1[1] - seg[1] * g1[0]
    assert abs(cross.item()) < 1e-6
    assert g1.norm().item() == pytest.approx(0.5 / 0.5, rel=1e-5)  # |sin θ| / dt
    before, after = sgd_step_reduces(lambda x: speed_penalty(x), left)
    assert after < before
    w2 = left.clone().requires_grad_(True)
    speed_penalty(w2, heading_grad=True).backward()
    assert abs((seg[0] * w2.grad[0, 1, 1] - seg[1] * w2.grad[0, 1, 0]).item()) > 1e-3


def test_compute_penalties_and_config() -> None:
    labels = {
        "traffic_light": RED,
        "stop_line": LINE_X5,
        "stop_sign": torch.tensor([1]),
        "waypoints": STRAIGHT,
    }
    pens = compute_penalties(STRAIGHT, labels, PenaltyConfig())
    assert pens["red_light"].item() == pytest.approx(1.0)
    assert pens["stop_sign"].item() == pytest.approx(2.0 / 0.5 - 1.0)
    assert pens["speed"].item() == 0.0
    rel = compute_penalties(STRAIGHT, labels, PenaltyConfig.release())
    # Release: c = (.4, .3, .2, .1) on clamp(d + 2.45, 0, 5)² = (0, 1.45², 3.45², 5²).
    expected = 0.3 * 1.45**2 + 0.2 * 3.45**2 + 0.1 * 25.0
    assert rel["red_light"].item() == pytest.approx(expected, rel=1e-5)
    with pytest.raises(KeyError, match="stop_line"):
        compute_penalties(STRAIGHT, {"traffic_light": RED, "stop_sign": RED}, PenaltyConfig())
    cfg = PenaltyConfig.release()
    assert PenaltyConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="red_light_states"):
        PenaltyConfig(red_light_states=(7,))
    with pytest.raises(ValueError, match="heading_span"):
        PenaltyConfig(heading_span="later")
    with pytest.raises(ValueError, match="unknown PenaltyConfig fields"):
        PenaltyConfig.from_dict({"lambda": 1})
