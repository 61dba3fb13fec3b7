"""The privileged student: its raster is the labels' geometry, it trains and drives like the others."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import pcsg_bench  # noqa: F401  (registers the env)
from pcsg_bench.agents.driving import CheckpointAgent, PrivilegedStudentAgent
from pcsg_bench.agents.privileged import (
    RASTER_CHANNELS,
    PrivilegedConfig,
    PrivilegedStudent,
    _cell_centres,
    privileged_raster,
)
from pcsg_bench.agents.training import TrainConfig, train
from pcsg_bench.expert.autopilot import Expert
from tests.agents.test_training import write_tiny_dataset

PX_PER_M = 4.0  # the small preset's lidar_bev / seg_topdown grid
SIZE = 128


def _labels(light: int, stop: int, line: list[list[float]] | None) -> dict[str, torch.Tensor]:
    seg = torch.zeros(1, SIZE, SIZE, dtype=torch.uint8)
    seg[0, :10, :] = 2  # a row of vehicles at the far edge
    stop_line = torch.full((1, 2, 2), float("nan")) if line is None else torch.tensor([line])
    return {
        "seg_topdown": seg,
        "traffic_light": torch.tensor([light]),
        "stop_sign": torch.tensor([stop]),
        "stop_line": stop_line,
    }


def test_the_raster_draws_segmentation_and_the_stop_line_of_a_red_light_or_a_stop_sign():
    centres = _cell_centres(SIZE, PX_PER_M)
    # A stop line 10 m ahead across y in [-2, 2] m: rows 87/88 (x = 32 - (r + 0.5) / 4).
    line = [[10.0, -2.0], [10.0, 2.0]]
    red = privileged_raster(_labels(0, 0, line), centres, 1.0)[0]
    assert red.shape == (RASTER_CHANNELS, SIZE, SIZE)
    assert torch.equal(red[:4].sum(0), torch.ones(SIZE, SIZE))  # one-hot segmentation
    assert red[2, :10].all() and not red[2, 10:].any()
    rows, cols = torch.nonzero(red[4], as_tuple=True)
    x = 32 - (rows.float() + 0.5) / PX_PER_M
    y = 16 - (cols.float() + 0.5) / PX_PER_M
    assert (x - 10).abs().max() <= 0.5 and y.min() >= -2.5 and y.max() <= 2.5
    assert len(rows) >= 2 * 4 * 4  # 4 m long, 1 m wide: ≈ 64 cells
    assert not red[5].any()
    green = privileged_raster(_labels(2, 0, line), centres, 1.0)[0]
    assert not green[4:].any()
    stop = privileged_raster(_labels(3, 1, line), centres, 1.0)[0]
    assert torch.equal(stop[5], red[4]) and not stop[4].any()
    none = privileged_raster(_labels(0, 1, None), centres, 1.0)[0]
    assert not none[4:].any()


def test_the_drawn_stop_line_lies_on_the_stop_line_of_the_top_down_segmentation():
    # smoke/signal-left: the expert drives up to its first signalised junction.
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors="small").unwrapped
    obs, _ = env.reset(seed=0, options={"route": "smoke/signal-left"})
    expert = Expert()
    expert.bind(env)
    expert.reset(env.route.public_info())
    for _ in range(400):
        labels = env.labels()
        line = labels["stop_line"]
        if np.isfinite(line).all() and 6.0 < line[:, 0].mean() < 25.0:
            break
        obs, *_ = env.step(expert.act(obs))
    else:
        pytest.fail("no stop line came within 25 m")
    batch = {k: torch.from_numpy(np.asarray(labels[k]))[None] for k in ("seg_topdown", "stop_line")}
    batch["traffic_light"], batch["stop_sign"] = torch.tensor([0]), torch.tensor([0])
    drawn = privileged_raster(batch, _cell_centres(SIZE, PX_PER_M), 1.0)[0, 4].bool()
    marking = torch.from_numpy(labels["seg_topdown"] == 3)
    assert drawn.sum() > 20
    assert (drawn & marking).sum() / drawn.sum() > 0.5  # the label's line is the painted one


def test_the_student_learns_and_reads_its_raster_and_speed_only():
    torch.manual_seed(0)
    model = PrivilegedStudent(PrivilegedConfig.small())
    batch = {
        **_labels(0, 0, [[10.0, -2.0], [10.0, 2.0]]),
        "measurements": torch.tensor([[3.0, 0.0, 0.0, 0.0]]),
        "target_point": torch.tensor([[20.0, 0.0]]),
    }
    out = model(batch)["waypoints"]
    assert out.shape == (1, 4, 2)
    other_controls = {**batch, "measurements": torch.tensor([[3.0, 1.0, 1.0, 1.0]])}
    assert torch.equal(model(other_controls)["waypoints"], out)  # the last controls: unread
    assert not torch.equal(model({**batch, "traffic_light": torch.tensor([2])})["waypoints"], out)
    with pytest.raises(KeyError, match="seg_topdown"):
        model({k: v for k, v in batch.items() if k != "seg_topdown"})


def test_a_trained_student_drives_with_the_envs_labels(tmp_path: Path):
    data = write_tiny_dataset(tmp_path / "data")
    run = tmp_path / "run"
    cfg = TrainConfig(
        data=str(data), out=str(run), agent="privileged", epochs=1, batch_size=4, progress=False
    )
    best = train(cfg)
    with pytest.raises(ValueError, match="drive it with the 'privileged' agent"):
        CheckpointAgent(best)
    agent = PrivilegedStudentAgent(best)
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors=agent.sensors)
    obs, _ = env.reset(seed=0)
    agent.bind(env.unwrapped)
    agent.reset(env.unwrapped.route.public_info())
    for _ in range(3):
        action = agent.act(obs)
        assert action.shape == (3,) and np.isfinite(action).all()
        obs, *_ = env.step(action)
    assert agent.last_waypoints.shape == (4, 2)
