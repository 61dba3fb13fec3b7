"""PCSGUrban-v0: API conformance, determinism, bad input."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.random_agent import RandomAgent
from pcsg_bench.agents.route_follower import RouteFollower


def test_gymnasium_and_sb3_checkers_pass():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("PCSGUrban-v0", suite="smoke")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    messages = [str(w.message) for w in caught]
    # The only expected remark: CARLA's [steer, throttle, brake] box is not symmetric in [-1, 1].
    unexpected = [m for m in messages if "symmetric and normalized Box action space" not in m]
    assert unexpected == []


def test_registered_under_the_package_namespace():
    env = gym.make("pcsg_bench:PCSGUrban-v0", suite="smoke")
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(obs) == {"measurements", "target_point", "command"}
    assert info["status"] == "Running"


def rollout(seed: int, steps: int, agent_kind: str = "follower"):
    env = gym.make("PCSGUrban-v0", suite="smoke", route="smoke/signal-left").unwrapped
    obs, _ = env.reset(seed=seed)
    agent = RouteFollower(7.0) if agent_kind == "follower" else RandomAgent(seed)
    if agent.privileged:
        agent.bind(env)
    agent.reset(env.route.public_info())
    trace = []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(agent.act(obs))
        veh = [
            (round(float(v.position[0]), 9), round(float(v.position[1]), 9))
            for v in env.world.traffic.vehicles
        ]
        trace.append(
            (
                obs["measurements"].tobytes(),
                obs["target_point"].tobytes(),
                obs["command"],
                r,
                repr(info["events"]),
                tuple(veh),
            )
        )
        if term or trunc:
            obs, _ = env.reset(seed=seed + 1)
            if agent.privileged:
                agent.bind(env)
    return trace


def test_same_seed_same_episode_other_seed_differs():
    a = rollout(3, 500)
    b = rollout(3, 500)
    assert a == b
    c = rollout(4, 500)
    assert a != c


def test_observation_matches_the_contract():
    env = gym.make("PCSGUrban-v0", suite="smoke", route=0).unwrapped
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.array([0.3, 0.5, 0.0], dtype=np.float32))
    m = obs["measurements"]
    assert m.dtype == np.float32 and m.shape == (4,)
    assert m[1] == pytest.approx(0.3) and m[2] == pytest.approx(0.5) and m[3] == 0.0
    # The first sparse goal lies ahead of the ego (x forward) on its lane.
    tp = obs["target_point"]
    assert tp[0] > 0 and abs(tp[1]) < 5.0
    assert obs["command"] in range(6)


def test_bad_actions():
    env = gym.make("PCSGUrban-v0", suite="smoke").unwrapped
    env.reset(seed=0)
    for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0]):
        with pytest.raises(ValueError, match="NaN or infinite"):
            env.step(np.array(bad))
    with pytest.raises(ValueError, match="3 components"):
        env.step(np.zeros(2))
    obs, *_ = env.step(np.array([5.0, 2.0, -1.0]))  # clipped to the box
    assert obs["measurements"][1:].tolist() == [1.0, 1.0, 0.0]


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ValueError, match=r"valid suites: .*smoke"):
        gym.make("PCSGUrban-v0", suite="nope")
    with pytest.raises(ValueError, match=r"valid ids: .*smoke/signal-left"):
        gym.make("PCSGUrban-v0", suite="smoke", route="nope")
    with pytest.raises(ValueError, match="its towns"):
        gym.make("PCSGUrban-v0", suite="smoke", town="town01-like")
    with pytest.raises(ValueError, match="valid presets"):
        gym.make("PCSGUrban-v0", suite="smoke", sensors="huge")
    with pytest.raises(TypeError, match="unknown PCSGUrban-v0 argument"):
        gym.make("PCSGUrban-v0", suite="smoke", colour="red")
    with pytest.raises(ValueError, match="vehicle_density"):
        gym.make("PCSGUrban-v0", suite="smoke", vehicle_density=-1.0)


def test_rewards_are_named_and_render_is_an_image():
    env = gym.make("PCSGUrban-v0", suite="smoke", render_mode="rgb_array")
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))
    assert set(info["rewards"]) >= {"progress", "collisions_vehicle", "red_light", "route_failure"}
    assert r == pytest.approx(sum(info["rewards"].values()))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # not a blank image


def test_step_before_reset_is_an_error():
    env = gym.make("PCSGUrban-v0", suite="smoke").unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))


def test_a_passed_goal_is_popped_even_beyond_the_reach_radius():
    # A car that widens a turn passes its goal more than 4 m away: the target must not stay behind.
    env = gym.make("PCSGUrban-v0", suite="smoke", route=0).unwrapped
    env.reset(seed=0)
    sparse, ego = env.route.sparse, env.world.ego
    direction = (sparse[2] - sparse[1]) / np.linalg.norm(sparse[2] - sparse[1])
    normal = np.array([-direction[1], direction[0]])
    ego.heading = float(np.arctan2(direction[1], direction[0]))
    # The rear axle 2 m past goal 1 and 6 m beside it (GOAL_REACHED is 4 m).
    ego.position = sparse[1] + 6.0 * normal + (2.0 + ego.spec.rear_axle_offset) * direction
    assert np.linalg.norm(ego.rear_axle - sparse[1]) > 4.0
    tp = env._observation()["target_point"]
    assert tp[0] > 0, f"target behind the car: {tp}"
    expected = (sparse[2] - ego.rear_axle) @ direction
    assert tp[0] == pytest.approx(expected, abs=1e-3)


def _drive(env, steps: int) -> list[bytes]:
    trace = []
    for k in range(steps):
        obs, _r, term, trunc, _info = env.step(np.array([0.1 * np.sin(k / 7), 0.6, 0.0]))
        ego = env.world.ego
        trace.append(np.array([*ego.position, ego.heading, *obs["target_point"]]).tobytes())
        if term or trunc:
            break
    return trace


def test_a_fork_continues_the_episode_and_never_touches_the_original():
    def started():
        env = gym.make("PCSGUrban-v0", suite="town05-short-like", route=0).unwrapped
        env.reset(seed=3)
        _drive(env, 40)
        return env

    env, twin = started(), started()
    fork = env.fork()
    assert fork.sensor_suite is None and fork.world.town is env.world.town
    ahead = _drive(fork, 120)  # the fork drives ahead (traffic, scenarios, criteria and all) ...
    own = _drive(twin, 120)
    assert _drive(env, 120) == own  # ... the original is as if it had never been forked
    assert ahead == own  # and the fork's future under the same actions is the env's own
    with pytest.raises(gym.error.ResetNeeded):
        gym.make("PCSGUrban-v0", suite="smoke").unwrapped.fork()
