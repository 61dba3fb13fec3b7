"""gym.make_vec("PCSGUrban-v0") in every vectorization mode, and the vector entry point's rule."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.criteria import CriteriaConfig
from pcsg_bench.envs.vector_env import PCSGUrbanVectorEnv, faster_backend

MODES = ("sync", "async", "vector_entry_point")
KWARGS = {"suite": "smoke"}
ACTIONS = np.array([[0.0, 0.6, 0.0], [0.1, 0.3, 0.0]], dtype=np.float32)
# A route that times out after 5 steps (0.5 s): the autoreset is reached in a few steps.
SHORT = {"suite": "smoke", "criteria": CriteriaConfig(timeout_per_m=0.0, timeout_extra=0.45)}


def trace(env: gym.vector.VectorEnv, seed: int, steps: int) -> list[dict]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(ACTIONS)
        out.append(obs)
    return out


def assert_same(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=key)


@pytest.fixture(scope="module")
def traces() -> dict[str, list[dict]]:
    out = {}
    for mode in MODES:
        env = gym.make_vec("PCSGUrban-v0", num_envs=2, vectorization_mode=mode, **KWARGS)
        try:
            out[mode] = trace(env, seed=11, steps=4)
        finally:
            env.close()
    return out


@pytest.mark.parametrize("mode", MODES)
def test_every_mode_steps_and_gives_the_same_observations_as_sync(traces, mode):
    assert_same(traces[mode], traces["sync"])
    moved = traces[mode][-1]["measurements"][:, 0]
    assert (moved > 0).all()  # both copies drove


def test_copy_i_is_seeded_with_seed_plus_i_like_a_single_env(traces):
    for i in range(2):
        single = gym.make("PCSGUrban-v0", **KWARGS)
        obs, _ = single.reset(seed=11 + i)
        for key in obs:
            np.testing.assert_array_equal(traces["vector_entry_point"][0][key][i], obs[key])
    # The two copies are different episodes.
    assert not np.array_equal(*traces["sync"][0]["target_point"])


def test_no_mode_given_builds_the_entry_point_with_the_batched_dict_space():
    env = gym.make_vec("PCSGUrban-v0", num_envs=2, **KWARGS)
    try:
        assert isinstance(env.unwrapped, PCSGUrbanVectorEnv)
        assert env.unwrapped.choice.backend == "sync"  # no sensors
        single = gym.make("PCSGUrban-v0", **KWARGS).observation_space
        assert env.single_observation_space == single
        assert env.observation_space == batch_space(single, 2)
        assert isinstance(env.observation_space, spaces.Dict)
        assert env.observation_space["command"] == spaces.MultiDiscrete([6, 6])
        assert env.action_space.shape == (2, 3)
        assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    finally:
        env.close()


def check_vector_env(env: gym.vector.VectorEnv, steps: int) -> list[np.ndarray]:
    """Gymnasium has no vector check_env: spaces, shapes, dtypes and flags of every step."""
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and isinstance(info, dict)
    ends = []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        for key, space in env.observation_space.items():
            assert obs[key].shape == space.shape and obs[key].dtype == space.dtype, key
        assert reward.shape == (env.num_envs,) and reward.dtype == np.float64
        assert terminated.dtype == truncated.dtype == np.bool_
        assert terminated.shape == truncated.shape == (env.num_envs,)
        ends.append(terminated | truncated)
    return ends


def test_the_entry_point_autoresets_a_finished_copy_on_the_next_step():
    env = gym.make_vec("PCSGUrban-v0", num_envs=2, vectorization_mode="vector_entry_point", **SHORT)
    try:
        ends = check_vector_env(env, steps=7)
        assert ends[4].all() and not any(e.any() for e in ends[:4])  # 5 steps of 0.1 s > 0.45 s
        assert not ends[5].any()  # the autoreset step: a fresh episode, not a step past the end
        assert env.unwrapped.inner.envs[0].unwrapped.world.time == pytest.approx(0.1)
    finally:
        env.close()


def test_the_async_backend_with_sensors_batches_the_images():
    env = PCSGUrbanVectorEnv(2, backend="async", sensors="small", **SHORT)
    try:
        assert env.observation_space["rgb"].shape == (2, 96, 128, 3)
        assert env.observation_space["lidar_bev"].shape == (2, 2, 128, 128)
        ends = check_vector_env(env, steps=6)
        assert ends[4].all() and not ends[5].any()
    finally:
        env.close()


def test_the_rule_picks_async_only_for_sensors_with_a_core_per_worker_and_one_more():
    assert faster_backend(2, None, cores=16).backend == "sync"
    assert faster_backend(2, "small", cores=2).backend == "sync"  # measured: sync is faster
    assert faster_backend(2, "small", cores=3).backend == "async"
    assert faster_backend(4, "small", cores=4).backend == "sync"
    assert faster_backend(1, "small", cores=16).backend == "sync"


def test_bad_arguments_are_refused_in_one_line():
    with pytest.raises(ValueError, match="unknown backend 'threads'"):
        PCSGUrbanVectorEnv(2, backend="threads")
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        PCSGUrbanVectorEnv(0)
    with pytest.raises(TypeError, match="unknown PCSGUrban-v0 argument"):
        gym.make_vec("PCSGUrban-v0", num_envs=2, vectorization_mode="vector_entry_point", nope=1)


def test_same_step_autoreset_hands_back_the_final_observation():
    env = PCSGUrbanVectorEnv(2, backend="sync", autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    try:
        env.reset(seed=0)
        for _ in range(5):
            obs, _, _, truncated, info = env.step(ACTIONS)
        assert truncated.all() and info["_final_obs"].all()
        assert (obs["measurements"][:, 0] == 0).all()  # already the next episode's first frame
        assert (info["final_obs"][0]["measurements"][0] > 0) and info["final_info"]["time"][0] > 0
    finally:
        env.close()
