"""The sensor suite inside PCSGUrban-v0: spaces, checkers, determinism, debug view."""

import warnings

import cv2
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.sensors.suite import SensorSuite, colorize_bev, colorize_segmentation


def test_presets_give_the_full_observation_contract():
    for preset, rgb, bev in (
        ("paper", (300, 400, 3), (2, 256, 256)),
        ("small", (96, 128, 3), (2, 128, 128)),
    ):
        env = gym.make("PCSGUrban-v0", suite="smoke", sensors=preset)
        space = env.observation_space
        assert set(space.spaces) == {"rgb", "lidar_bev", "measurements", "target_point", "command"}
        assert space["rgb"].shape == rgb and space["rgb"].dtype == np.uint8
        assert space["lidar_bev"].shape == bev and space["lidar_bev"].dtype == np.float32
        obs, _ = env.reset(seed=0)
        assert space.contains(obs)
        assert obs["lidar_bev"].max() <= 1.0 and obs["lidar_bev"].max() > 0.0
        env.close()


def test_checkers_pass_with_sensors():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("PCSGUrban-v0", suite="smoke", sensors="small")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    messages = [str(w.message) for w in caught]
    expected = ("symmetric and normalized Box action space", "image", "Box observation")
    unexpected = [m for m in messages if not any(e in m for e in expected)]
    assert unexpected == []


def rollout(seed: int, steps: int = 15) -> list[bytes]:
    env = gym.make(
        "PCSGUrban-v0", suite="smoke", route="smoke/signal-left", sensors="small"
    ).unwrapped
    obs, _ = env.reset(seed=seed)
    agent = RouteFollower(7.0)
    agent.bind(env)
    out = []
    for _ in range(steps):
        obs, *_ = env.step(agent.act(obs))
        labels = env.labels()
        out.append(
            obs["rgb"].tobytes()
            + obs["lidar_bev"].tobytes()
            + labels["seg_front"].tobytes()
            + labels["seg_topdown"].tobytes()
        )
    return out


def test_same_seed_same_frames_other_seed_differs():
    a = rollout(5)
    assert a == rollout(5)
    assert a != rollout(6)


def test_debug_view_is_topdown_camera_and_bev():
    env = gym.make("PCSGUrban-v0", suite="smoke", sensors="small", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (480, 480 + 640 + 480, 3)
    camera = cv2.resize(obs["rgb"], (640, 480), interpolation=cv2.INTER_NEAREST)
    assert np.array_equal(frame[30:, 480:1120], camera[30:])  # the label text sits at the top
    bev = cv2.resize(colorize_bev(obs["lidar_bev"]), (480, 480), interpolation=cv2.INTER_NEAREST)
    assert np.array_equal(frame[30:, 1120:], bev[30:])
    env.close()


def test_env_labels_need_sensors():
    env = gym.make("PCSGUrban-v0", suite="smoke").unwrapped
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="sensors"):
        env.labels()


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="paper"):
        SensorSuite("huge")
    with pytest.raises(ValueError, match="lidar_bev"):
        colorize_bev(np.zeros((3, 4, 4)))
    with pytest.raises(ValueError, match=r"classes 0\.\.3"):
        colorize_segmentation(np.full((2, 2), 7, np.uint8))
