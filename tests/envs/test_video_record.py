"""Gymnasium's ``RecordVideo`` wrapper on the env (needs moviepy: the ``video`` extra)."""

import gymnasium as gym
import pytest
from gymnasium.wrappers import RecordVideo

import pcsg_bench  # noqa: F401  (registers PCSGUrban-v0)
from tests.envs.test_video import probe

pytest.importorskip("moviepy", reason="RecordVideo needs moviepy: pip install 'pcsg-bench[video]'")

STEPS = 12


def test_record_video_writes_an_mp4_of_the_episode(tmp_path):
    env = gym.make("PCSGUrban-v0", suite="smoke", render_mode="rgb_array", max_episode_steps=STEPS)
    folder = tmp_path / "videos"  # a new folder: RecordVideo warns when it overwrites one
    env = RecordVideo(env, str(folder), episode_trigger=lambda _: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.low * 0)  # stand still
        done = terminated or truncated
    env.close()
    videos = sorted(folder.glob("*.mp4"))
    assert [v.name for v in videos] == ["rl-video-episode-0.mp4"]
    meta, frames = probe(videos[0])
    assert meta["fps"] == env.metadata["render_fps"] == 10
    assert len(frames) == STEPS + 1  # the reset frame and one per step
    assert meta["size"] == (480, 480) and frames[0].mean() > 20  # the debug view, not black
