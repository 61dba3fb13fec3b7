"""PCSGUrban-v0's misuse contract: no step after the end, strict actions, checked seeds and options."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import OrderEnforcing

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.urban_env import ResetNeededError


def empty_env(**kwargs):
    """A smoke route without traffic: it ends in ~200 steps when followed."""
    return gym.make(
        "PCSGUrban-v0",
        suite="smoke",
        route=0,
        vehicle_density=0.0,
        pedestrian_density=0.0,
        **kwargs,
    )


def drive_to_the_end(env, action=None):
    """Step (following the route, or with a fixed ``action``) until the route ends."""
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    agent = RouteFollower(10.0)
    agent.bind(base)
    agent.reset(base.route.public_info())
    for _ in range(4000):
        obs, _reward, term, trunc, info = env.step(agent.act(obs) if action is None else action)
        if term or trunc:
            return term, trunc, info
    raise AssertionError("the route did not end")


@pytest.mark.parametrize("action", [None, [0.6, 1.0, 0.0]], ids=["completed", "timed-out"])
def test_step_after_the_end_is_refused_until_reset(action):
    env = empty_env()
    term, trunc, info = drive_to_the_end(env, action)
    assert (term, trunc) == ((True, False) if action is None else (False, True))
    for _ in range(3):  # the issue: 200 steps after the end paid +10 completion each
        with pytest.raises(ResetNeededError, match=r"call reset\(\) first: the route ended"):
            env.step([0.0, 1.0, 0.0])
    assert env.unwrapped.criteria.status == info["status"]  # nothing moved after the end
    # Either except clause catches it: Gymnasium's and the unwrapped env's historical one.
    with pytest.raises(gym.error.ResetNeeded):
        env.unwrapped.step([0.0, 1.0, 0.0])
    with pytest.raises(RuntimeError):
        env.unwrapped.step([0.0, 1.0, 0.0])
    env.reset(seed=1)
    _, reward, term, trunc, _ = env.step([0.0, 0.0, 1.0])
    assert not (term or trunc) and reward == 0.0


def test_step_before_reset_refused_wrapped_and_unwrapped():
    env = empty_env()
    wrapper, found = env, False
    while isinstance(wrapper, gym.Wrapper):
        found |= isinstance(wrapper, OrderEnforcing)
        wrapper = wrapper.env
    assert found, "gym.make must keep OrderEnforcing"
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ResetNeededError, match=r"reset\(\) before step\(\)"):
        empty_env().unwrapped.step(np.zeros(3, dtype=np.float32))
    closed = empty_env().unwrapped
    closed.reset(seed=0)
    closed.close()
    with pytest.raises(ResetNeededError):
        closed.step(np.zeros(3, dtype=np.float32))


BAD_ACTIONS = {
    "shape (1,3)": (np.zeros((1, 3)), "shape \\(1, 3\\)"),
    "shape (3,1)": (np.zeros((3, 1)), "shape \\(3, 1\\)"),
    "shape (2,)": (np.zeros(2), "3 components"),
    "shape (4,)": (np.zeros(4), "3 components"),
    "scalar": (0.5, "shape \\(\\)"),
    "nested list": ([[0.0, 1.0, 0.0]], "3 components"),
    "list of 2": ([0.0, 1.0], "3 components"),
    "string": ("0 1 0", "real numbers.*str"),
    "list of strings": (["0", "1", "0"], "action\\[0\\] must be a real number"),
    "bool array": (np.array([True, False, True]), "dtype bool"),
    "bool list": ([0.0, True, 0.0], "action\\[1\\] must be a real number, got bool"),
    "np.bool_ in list": ([0.0, 0.5, np.bool_(False)], "action\\[2\\] must be a real number"),
    "complex array": (np.array([0.1j, 0.0, 0.0]), "dtype complex"),
    "complex list": ([0.0, 1j, 0.0], "got complex"),
    "object array": (np.array([0.0, 1.0, 0.0], dtype=object), "dtype object"),
    "None": (None, "real numbers.*NoneType"),
    "dict": ({"steer": 0.0}, "real numbers.*dict"),
    "bytes": (b"abc", "real numbers"),
    "huge int": ([10**400, 0, 0], "too large"),
    "NaN": (np.array([np.nan, 0.0, 0.0]), "NaN or infinite"),
    "inf": ([0.0, float("inf"), 0.0], "NaN or infinite"),
    "-inf float32": (np.array([0.0, 0.0, -np.inf], dtype=np.float32), "NaN or infinite"),
}


@pytest.mark.parametrize("name", list(BAD_ACTIONS))
def test_bad_actions_are_value_errors_and_leave_the_env_intact(name):
    action, message = BAD_ACTIONS[name]
    env = empty_env().unwrapped
    env.reset(seed=0)
    time = env.world.time
    with pytest.raises(ValueError, match=message):
        env.step(action)
    assert env.world.time == time
    env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))  # still usable
    assert env.world.time > time


@pytest.mark.parametrize(
    "action",
    [
        [0.5, 1, 0],
        (0.5, np.float32(1.0), np.int64(0)),
        np.array([0.5, 1.0, 0.0], dtype=np.float64),
        np.array([1, 1, 0], dtype=np.int32),
        np.array([0.5, 1.0, 0.0], dtype=np.float16),
        [5.0, 2.0, -1.0],  # out of range: clipped (documented)
    ],
    ids=["list", "tuple of numpy scalars", "float64", "int32", "float16", "out of range"],
)
def test_real_actions_of_three_are_accepted(action):
    env = empty_env().unwrapped
    env.reset(seed=0)
    obs, *_ = env.step(action)
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        (-1, "0..4294967295, got -1"),
        (2**32, "0..4294967295, got 4294967296"),
        (10**30, "0..4294967295"),
        (True, "got bool"),
        (np.bool_(True), "got bool"),
        (1.0, "got float"),
        ("3", "got str"),
        ([3], "got list"),
    ],
)
def test_bad_seeds_are_value_errors(seed, message):
    env = empty_env()
    with pytest.raises(ValueError, match=message):
        env.reset(seed=seed)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"route": 99}, "out of range"),
        ({"route": -1}, "out of range"),
        ({"route": "nope"}, "valid ids"),
        ({"route": True}, "unknown route True"),
        ({"route": 0.0}, "unknown route 0.0"),
        ({"routes": 0}, "unknown reset option.*'routes'.*valid: \\['route'\\]"),
        ([("route", 0)], "must be a dict or None, got list"),
    ],
)
def test_bad_reset_options_are_value_errors_and_leave_the_env_intact(options, message):
    env = empty_env().unwrapped
    env.reset(seed=0)
    route, world = env.route, env.world
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)
    assert env.route is route and env.world is world
    env.step([0.0, 1.0, 0.0])


def test_numpy_seeds_and_route_indices_are_integers():
    env = empty_env().unwrapped
    a, _ = env.reset(seed=np.int64(7), options={"route": np.int32(1)})
    route = env.route.route_id
    b, _ = env.reset(seed=7, options={"route": 1})
    assert route == env.route.route_id == "smoke/stop-right"
    assert a["target_point"].tobytes() == b["target_point"].tobytes()
    env.reset(seed=2**32 - 1)
    env.reset(seed=None, options={})
