"""The learned brake for road users: its label, its counts, the network, the loss, warm start, driving."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from pcsg_bench.agents.brake_head import BrakeCounts, brake_loss, road_user_brake
from pcsg_bench.agents.checkpoint import save_checkpoint
from pcsg_bench.agents.pcsg import PCSG, PCSGConfig, PCSGLoss
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.agents.training import METRIC_KEYS, TrainConfig, train
from tests.agents.test_driving_agent import numpy_obs
from tests.agents.test_training import weights, write_tiny_dataset

#: hazards (vehicle, pedestrian, red_light, stop_sign) and control (steer, throttle, brake).
HAZARDS = torch.tensor([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 0]])
CONTROL = torch.tensor([[0, 0, 1.0], [0, 0, 0.4], [0, 0, 1.0], [0, 0.7, 0], [0, 0, 1.0]])


def test_the_label_is_a_brake_for_a_vehicle_or_a_pedestrian_only() -> None:
    # Braking for a vehicle, for a pedestrian: yes; for a red light, a constrained cruise
    # without brake, a brake with no hazard: no.
    assert road_user_brake(HAZARDS, CONTROL).tolist() == [True, True, False, False, False]


def test_counts_give_precision_and_recall_and_merge() -> None:
    labels = {"hazards": HAZARDS, "control": CONTROL}
    logits = torch.tensor([3.0, -3.0, 3.0, -3.0, -3.0])  # one hit, one miss, one false alarm
    whole = BrakeCounts()
    whole.add(logits, labels, 0.5)
    assert (whole.true_pos, whole.false_pos, whole.false_neg) == (1, 1, 1)
    assert whole.metrics("val") == {"val_brake_precision": 0.5, "val_brake_recall": 0.5}
    a, b = BrakeCounts(), BrakeCounts()
    a.add(logits[:2], {k: v[:2] for k, v in labels.items()}, 0.5)
    b.add(logits[2:], {k: v[2:] for k, v in labels.items()}, 0.5)
    assert BrakeCounts.merged([a, b]) == whole
    assert BrakeCounts().metrics("val") == {"val_brake_precision": None, "val_brake_recall": None}
    with pytest.raises(KeyError, match="hazards"):
        brake_loss(logits, {"control": CONTROL})


def test_the_head_exists_only_when_asked_and_its_loss_trains_it() -> None:
    cfg = PCSGConfig.small(measurements="none")
    plain, headed = PCSG(cfg), PCSG(dataclasses.replace(cfg, brake_head=True))
    assert not any(k.startswith("brake_head.") for k in plain.state_dict())
    assert set(headed.state_dict()) - set(plain.state_dict()) == {
        k for k in headed.state_dict() if k.startswith("brake_head.")
    }
    obs, labels = synthetic_batch("small", 5, torch.Generator().manual_seed(0))
    labels = {**labels, "hazards": HAZARDS.to(torch.uint8), "control": CONTROL}
    assert "brake" not in plain(obs)
    out = headed(obs)
    assert out["brake"].shape == (5,)
    loss, terms = PCSGLoss(headed.config)(out, labels)
    assert terms["brake"] == pytest.approx(float(brake_loss(out["brake"].detach(), labels)))
    _, plain_terms = PCSGLoss(dataclasses.replace(headed.config, w_brake=0.0))(out, labels)
    assert terms["total"] == pytest.approx(plain_terms["total"] + 0.5 * terms["brake"], rel=1e-5)
    loss.backward()
    assert headed.brake_head[0].weight.grad.abs().sum() > 0
    assert "hazards" not in PCSGConfig.small().label_features()
    assert headed.config.label_features()[-2:] == ("hazards", "control")
    with pytest.raises(ValueError, match="brake_threshold"):
        PCSGConfig.small(brake_head=True, brake_threshold=1.0)


def test_a_run_adds_the_head_to_a_checkpoint_without_one(tmp_path: Path) -> None:
    data = write_tiny_dataset(tmp_path / "data", episodes_per_town=1, frames=8)
    base = dict(data=str(data), epochs=1, batch_size=4, progress=False, threads=1)
    a = train(TrainConfig(out=str(tmp_path / "a"), measurements="none", **base)).parent
    b = train(
        TrainConfig(
            out=str(tmp_path / "b"),
            measurements="none",
            brake_head=True,
            init=str(a / "last"),
            lr=1e-12,
            **base,
        )
    ).parent
    wa, wb = weights(a / "last"), weights(b / "last")
    assert {k for k in wb if k not in wa} == {k for k in wb if k.startswith("brake_head.")}
    params = [k for k in wa if "running" not in k and "num_batches" not in k]
    assert all(torch.allclose(wa[k], wb[k], atol=1e-6) for k in params)
    record = (b / "metrics.jsonl").read_text().splitlines()[-1]
    assert {"val_brake_precision", "val_brake_recall"} <= set(METRIC_KEYS)
    assert '"brake":' in record  # the term is logged
    with pytest.raises(ValueError, match="warm start"):  # other options still refuse
        train(TrainConfig(out=str(tmp_path / "c"), brake_head=True, init=str(a / "last"), **base))
    with pytest.raises(ValueError, match="no brake head"):
        TrainConfig(out=str(tmp_path / "d"), agent="late_fusion", brake_head=True, **base)


@pytest.mark.parametrize("bias", [20.0, -20.0])
def test_the_agent_brakes_when_the_head_says_so(tmp_path: Path, bias: float) -> None:
    torch.manual_seed(0)
    cfg = PCSGConfig.small(measurements="none", brake_head=True)
    model = PCSG(cfg).eval()
    with torch.no_grad():
        model.brake_head[-1].bias.fill_(bias)  # probability 1 or 0 whatever the input
    headed = save_checkpoint(tmp_path / "headed", model, cfg)
    plain_cfg = dataclasses.replace(cfg, brake_head=False)
    plain_model = PCSG(plain_cfg).eval()
    plain_model.load_state_dict(model.state_dict(), strict=False)
    plain = save_checkpoint(tmp_path / "plain", plain_model, plain_cfg)
    obs = numpy_obs("small", 0, speed=3.0)
    agent, reference = (
        make_agent("pcsg", checkpoint=str(headed)),
        make_agent("pcsg", checkpoint=str(plain)),
    )
    agent.reset({})
    reference.reset({})
    got, want = agent.act(obs), reference.act(obs)
    np.testing.assert_array_equal(agent.last_waypoints, reference.last_waypoints)
    if bias > 0:
        assert agent.last_brake_prob == pytest.approx(1.0)
        assert got[1] == 0.0 and got[2] == 1.0 and agent.controller.last["desired_speed"] == 0.0
    else:
        assert agent.last_brake_prob == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_array_equal(got, want)
    assert reference.last_brake_prob is None
