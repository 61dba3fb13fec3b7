"""The RL observation: channel-first uint8 images and one scaled vector, stacked oldest first."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from pcsg_bench.envs.road.routes import RouteOption
from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.observation import VECTOR_SIZE, ObservationAdapter


def _obs(speed: float = 5.0, command: int = 2, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "measurements": np.array([speed, 0.25, 0.5, 0.0], dtype=np.float32),
        "target_point": np.array([100.0, -500.0], dtype=np.float32),
        "command": command,
        "rgb": rng.integers(0, 256, (96, 128, 3), dtype=np.uint8),
        "lidar_bev": (rng.integers(0, 256, (2, 128, 128)) / 255.0).astype(np.float32),
    }


def test_small_sensors_are_channel_first_uint8_images_and_a_scaled_vector():
    adapter = ObservationAdapter(RLEnvConfig(sensors="small"))
    obs = _obs()
    rl = adapter.reset(obs)
    assert adapter.observation_space.contains(rl)
    assert rl["rgb"].shape == (3, 96, 128) and rl["rgb"].dtype == np.uint8
    np.testing.assert_array_equal(rl["rgb"], np.moveaxis(obs["rgb"], -1, 0))
    # The BEV was k/255 exactly: scaling back gives the integers unchanged.
    np.testing.assert_array_equal(rl["lidar_bev"], np.rint(obs["lidar_bev"] * 255).astype(np.uint8))
    v = rl["vector"]
    assert v.shape == (VECTOR_SIZE,)
    np.testing.assert_allclose(v[:4], [0.5, 0.25, 0.5, 0.0])  # speed / 10 m/s
    np.testing.assert_allclose(v[4:6], [2.0, -4.0])  # 100 m / 50 m, -500 m clipped to -4
    assert v[6:].tolist() == [1.0 if i == RouteOption.STRAIGHT else 0.0 for i in range(6)]


def test_without_sensors_only_the_vector():
    adapter = ObservationAdapter(RLEnvConfig(sensors=None))
    assert set(adapter.observation_space.spaces) == {"vector"}
    assert set(adapter.reset(_obs())) == {"vector"}


def test_frame_stack_pads_with_the_first_frame_then_shifts_oldest_first():
    adapter = ObservationAdapter(RLEnvConfig(sensors="small", frame_stack=3))
    first, second = _obs(speed=1.0, seed=1), _obs(speed=2.0, seed=2)
    rl = adapter.reset(first)
    assert rl["rgb"].shape == (9, 96, 128) and rl["vector"].shape == (3 * VECTOR_SIZE,)
    speeds = rl["vector"][::VECTOR_SIZE]
    np.testing.assert_allclose(speeds, [0.1, 0.1, 0.1])
    rl = adapter.step(second)
    np.testing.assert_allclose(rl["vector"][::VECTOR_SIZE], [0.1, 0.1, 0.2])
    np.testing.assert_array_equal(rl["rgb"][6:], np.moveaxis(second["rgb"], -1, 0))
    np.testing.assert_array_equal(rl["rgb"][:3], np.moveaxis(first["rgb"], -1, 0))
    assert adapter.observation_space.contains(rl)


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="before reset"):
        ObservationAdapter(RLEnvConfig(sensors=None)).step(_obs())


def test_the_adapter_space_matches_the_env_presets():
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors="small")
    obs, _ = env.reset(seed=0)
    rl = ObservationAdapter(RLEnvConfig(sensors="small")).reset(obs)
    assert ObservationAdapter(RLEnvConfig(sensors="small")).observation_space.contains(rl)


@pytest.mark.parametrize(
    ("field", "value"),
    [("sensors", "huge"), ("frame_stack", 0), ("action", "steer"), ("stall_timeout", -1.0)],
)
def test_bad_config_values_are_refused(field, value):
    with pytest.raises(ValueError, match=field if field != "sensors" else "huge"):
        RLEnvConfig(**{field: value})
