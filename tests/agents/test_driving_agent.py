"""Checkpoint driving agents: loading, sensor preset, known-answer actions, errors, closed loop."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from pcsg_bench.agents.checkpoint import load_checkpoint, save_checkpoint
from pcsg_bench.agents.controller import WaypointController
from pcsg_bench.agents.creep import CreepConfig
from pcsg_bench.agents.driving import CheckpointAgent, LateFusionAgent, PCSGAgent
from pcsg_bench.agents.late_fusion import LateFusion, LateFusionConfig
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.agents.training import TrainConfig, train
from pcsg_bench.envs.sensors import get_sensor_preset
from pcsg_bench.rollout import run_episode
from tests.agents.test_training import write_tiny_dataset


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A P-CSG run trained for one epoch on a tiny synthetic dataset."""
    root = tmp_path_factory.mktemp("drive")
    data = write_tiny_dataset(root / "data", episodes_per_town=1, frames=8)
    cfg = TrainConfig(
        data=str(data), out=str(root / "run"), epochs=1, batch_size=4, progress=False, threads=1
    )
    train(cfg)
    return root / "run"


@pytest.fixture(scope="module")
def late_fusion_ckpt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    torch.manual_seed(0)
    cfg = LateFusionConfig.small()
    return save_checkpoint(tmp_path_factory.mktemp("lf") / "ckpt", LateFusion(cfg), cfg)


def numpy_obs(preset: str, seed: int, speed: float = 4.0) -> dict:
    """One env-like observation (numpy arrays, no batch dimension)."""
    obs, _ = synthetic_batch(preset, 1, torch.Generator().manual_seed(seed))
    out = {k: v[0].numpy() for k, v in obs.items()}
    out["measurements"][0] = speed
    out["command"] = int(out["command"])
    return out


def expected_action(ckpt: Path, observations: list[dict]) -> list[np.ndarray]:
    """Independent reference: the loaded model's waypoints through a fresh PID controller,
    computed on one thread like the agent (other thread counts change the last float bits)."""
    model, _, _ = load_checkpoint(ckpt)
    ctrl = WaypointController()
    actions = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for obs in observations:
            batch = {
                k: torch.from_numpy(np.asarray(obs[k]))[None]
                for k in ("rgb", "lidar_bev", "measurements", "target_point")
            }
            with torch.no_grad():
                wp = model(batch)["waypoints"][0].numpy()
            actions.append(ctrl.control(wp, float(obs["measurements"][0])))
    finally:
        torch.set_num_threads(threads)
    return actions


def test_pcsg_agent_drives_its_predicted_waypoints(run_dir: Path) -> None:
    agent = make_agent("pcsg", checkpoint=str(run_dir / "best"))
    assert isinstance(agent, PCSGAgent) and agent.sensors == "small" and agent.name == "pcsg"
    assert not agent.privileged and agent.metadata["epoch"] == 1
    observations = [numpy_obs("small", s, speed=float(s)) for s in range(4)]
    want = expected_action(run_dir / "best", observations)
    agent.reset({})
    threads = torch.get_num_threads()
    got = [agent.act(o) for o in observations]
    assert torch.get_num_threads() == threads  # one inference thread, process setting restored
    for g, w in zip(got, want, strict=True):
        assert g.dtype == np.float32 and g.shape == (3,)
        assert -1.0 <= g[0] <= 1.0 and 0.0 <= g[1] <= 0.75 and g[2] in (0.0, 1.0)
        np.testing.assert_array_equal(g, w)
    assert agent.last_waypoints.shape == (4, 2)
    # reset clears the PID histories: the same observations give the same actions again.
    agent.reset({})
    np.testing.assert_array_equal(agent.act(observations[0]), want[0])


def test_a_creeping_agent_drives_the_network_until_it_has_stood_long_enough(run_dir: Path) -> None:
    standing = numpy_obs("small", 3, speed=0.0)
    standing["lidar_bev"][:] = 0.0  # nothing ahead (nor anywhere)
    want = expected_action(run_dir / "best", [standing] * 5)
    agent = make_agent(
        "pcsg", checkpoint=str(run_dir / "best"), creep=CreepConfig(standing_s=0.5, speed=3.0)
    )
    agent.reset({})
    for step in range(4):  # 4 steps of 0.1 s standing: the network's own actions
        np.testing.assert_array_equal(agent.act(standing), want[step])
    agent.act(standing)  # the 5th: creep, at least 3 m/s wanted
    assert agent.controller.last["desired_speed"] >= 3.0 and agent.creep.creeps == 1
    agent.reset({})
    assert agent.creep.creeps == 0
    np.testing.assert_array_equal(agent.act(standing), want[0])


def test_late_fusion_agent_and_generic_agent(late_fusion_ckpt: Path, run_dir: Path) -> None:
    lf = make_agent("late_fusion", checkpoint=late_fusion_ckpt)
    assert isinstance(lf, LateFusionAgent) and lf.sensors == "small" and lf.kind == "late_fusion"
    obs = numpy_obs("small", 7)
    lf.reset({})
    np.testing.assert_array_equal(lf.act(obs), expected_action(late_fusion_ckpt, [obs])[0])
    for ckpt, kind in ((late_fusion_ckpt, "late_fusion"), (run_dir / "last", "pcsg")):
        assert CheckpointAgent(ckpt).kind == kind


def test_clear_errors(run_dir: Path, late_fusion_ckpt: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nowhere"):
        PCSGAgent(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match=r"training run directory.*best"):
        PCSGAgent(run_dir)
    with pytest.raises(ValueError, match=r"'late_fusion' model.*PCSGAgent"):
        PCSGAgent(late_fusion_ckpt)
    with pytest.raises(ValueError, match="'pcsg' model"):
        make_agent("late_fusion", checkpoint=run_dir / "best")
    agent = PCSGAgent(run_dir / "best")
    obs = numpy_obs("small", 1)
    with pytest.raises(KeyError, match="sensors='small'"):
        agent.act({k: v for k, v in obs.items() if k not in ("rgb", "lidar_bev")})
    with pytest.raises(ValueError, match=r"rgb.*needs \(96, 128, 3\)"):
        agent.act({**obs, "rgb": np.zeros((300, 400, 3), np.uint8)})


class StandInSensors(gym.ObservationWrapper):
    """Adds constant camera/LiDAR images of a preset's shapes (for the closed-loop plumbing)."""

    def __init__(self, env: gym.Env, preset: str) -> None:
        super().__init__(env)
        p = get_sensor_preset(preset)
        self.images = {
            "rgb": np.full(p.rgb_shape, 128, np.uint8),
            "lidar_bev": np.zeros(p.lidar_bev_shape, np.float32),
        }

    def observation(self, observation: dict) -> dict:
        return {**observation, **self.images}


def test_closed_loop_through_rollout_with_stand_in_images(run_dir: Path) -> None:
    """The agent drives the smoke routes via ``run_episode`` (images replaced by constants, so
    this runs whether or not the sensor suite is available)."""
    agent = make_agent("pcsg", checkpoint=str(run_dir / "best"))
    env = StandInSensors(gym.make("PCSGUrban-v0", suite="smoke", max_episode_steps=60), "small")
    try:
        for route in (0, 1):
            result = run_episode(env, agent, seed=route, route=route)
            assert result.error is None, result.error
            assert result.steps == 60 and result.summary["status"] == "Running"
            assert result.duration_game == pytest.approx(6.0)
    finally:
        env.close()


def _sensors_ready() -> bool:
    return importlib.util.find_spec("pcsg_bench.envs.sensors.suite") is not None


@pytest.mark.skipif(
    not _sensors_ready(), reason="camera/LiDAR sensor suite (pcsg_bench.envs.sensors.suite) absent"
)
def test_closed_loop_smoke_routes(run_dir: Path) -> None:
    agent = make_agent("pcsg", checkpoint=str(run_dir / "best"))
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors=agent.sensors, max_episode_steps=150)
    try:
        for route in (0, 1):
            result = run_episode(env, agent, seed=route, route=route)
            assert result.error is None, result.error
            assert 1 <= result.steps <= 150
            assert result.route_id.startswith("smoke/")
            assert 0.0 <= result.summary["route_completion"] <= 100.0
            assert agent.last_waypoints is not None and np.isfinite(agent.last_waypoints).all()
    finally:
        env.close()
