"""Property-based fuzzing of PCSGUrban-v0's ``step()`` actions and ``reset()`` seeds and options.

Every valid input works and yields an observation inside the observation space; every invalid one
is a ``ValueError`` (never another exception) and leaves the env usable. The default run stays
small (a few seconds); ``pytest -m slow`` runs the bigger fuzz.
"""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import pcsg_bench  # noqa: F401

MAX_SEED = 2**32 - 1
# No example database: the fuzz writes nothing into the worktree.
FAST = settings(max_examples=60, deadline=None, database=None)
SLOW = settings(max_examples=1500, deadline=None, database=None)
RESETS = settings(
    max_examples=15, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)


@pytest.fixture(scope="module")
def env():
    """One smoke env for the module (building one per example would dominate the run)."""
    e = gym.make(
        "PCSGUrban-v0", suite="smoke", route=0, vehicle_density=0.0, pedestrian_density=0.0
    ).unwrapped
    e.reset(seed=0)
    return e


def running(env):
    """``env`` with a running route (random fuzzing may drive one to its timeout)."""
    if env.criteria.done:
        env.reset(seed=0)
    return env


finite = st.floats(allow_nan=False, allow_infinity=False)
finite32 = st.floats(allow_nan=False, allow_infinity=False, width=32)
real_scalar = st.one_of(finite, st.integers(-(10**6), 10**6), finite32.map(np.float32))
valid_actions = st.one_of(
    hnp.arrays(
        st.sampled_from([np.float16, np.float32, np.float64, np.int8, np.int64, np.uint16]),
        3,
        elements={"allow_nan": False, "allow_infinity": False},
    ),
    st.lists(real_scalar, min_size=3, max_size=3),
    st.tuples(real_scalar, real_scalar, real_scalar),
    hnp.arrays(np.float32, 3, elements=st.floats(-1.0, 1.0, width=32)),  # in range
)
not_a_number = st.one_of(
    st.booleans(),
    st.complex_numbers(),
    st.text(max_size=5),
    st.none(),
    st.just(np.bool_(True)),
    st.just([0.0]),
    st.just(np.array(0.5)),
)
invalid_actions = st.one_of(
    # Non-finite values in an otherwise valid array.
    hnp.arrays(np.float64, 3, elements=st.sampled_from([np.nan, np.inf, -np.inf, 0.0])).filter(
        lambda a: not np.all(np.isfinite(a))
    ),
    # Wrong shapes, (1, 3) and (3, 1) included.
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)).filter(
        lambda a: a.shape != (3,)
    ),
    # Not real dtypes.
    hnp.arrays(st.sampled_from([np.bool_, np.complex64, np.complex128, object, "U3", "S3"]), 3),
    # A list/tuple of 3 with at least one element that is not a real number.
    st.tuples(st.integers(0, 2), not_a_number, real_scalar, real_scalar).map(
        lambda t: [*t[2:][: t[0]], t[1], *t[2:][t[0] :]]
    ),
    st.lists(real_scalar, max_size=6).filter(lambda x: len(x) != 3),
    st.just([10**400, 0, 0]),  # beyond float range
    not_a_number,
    st.dictionaries(st.text(max_size=3), finite, max_size=3),
)


def check_valid_step(env, action):
    obs, reward, term, trunc, _info = running(env).step(action)
    assert env.observation_space.contains(obs)
    assert np.isfinite(reward)
    assert isinstance(term, bool) and isinstance(trunc, bool)


def check_invalid_step(env, action):
    env = running(env)
    time = env.world.time
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    assert env.world.time == time
    check_valid_step(env, np.array([0.0, 0.5, 0.0], dtype=np.float32))


@FAST
@given(action=valid_actions)
def test_valid_actions_step(env, action):
    check_valid_step(env, action)


@FAST
@given(action=invalid_actions)
def test_invalid_actions_are_value_errors(env, action):
    check_invalid_step(env, action)


@pytest.mark.slow
@SLOW
@given(action=st.one_of(valid_actions, invalid_actions))
def test_actions_big_fuzz(env, action):
    try:
        env = running(env)
        env._validate_action(action)
    except ValueError:
        check_invalid_step(env, action)
    else:
        check_valid_step(env, action)


@RESETS
@given(seed=st.one_of(st.integers(0, MAX_SEED), st.integers(0, 20)))
def test_valid_seeds_reset(env, seed):
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs) and info["status"] == "Running"


invalid_seeds = st.one_of(
    st.integers(max_value=-1),
    st.integers(min_value=MAX_SEED + 1),
    st.booleans(),
    st.floats(),
    st.text(max_size=4),
    st.just(np.bool_(False)),
    st.lists(st.integers(0, 9), max_size=2),
)
bad_routes = st.one_of(
    st.integers().filter(lambda i: not 0 <= i < 2),
    st.text(max_size=12).filter(lambda s: s not in ("smoke/signal-left", "smoke/stop-right")),
    st.floats(),
    st.booleans(),
    st.none(),
)
invalid_options = st.one_of(
    bad_routes.map(lambda r: {"route": r}),
    st.dictionaries(st.text(max_size=6).filter(lambda k: k != "route"), st.integers(), min_size=1),
    st.one_of(st.lists(st.integers(), max_size=2), st.integers(), st.text(max_size=4)),
)


@FAST
@given(seed=invalid_seeds)
def test_invalid_seeds_are_value_errors(env, seed):
    route = running(env).route
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)
    assert env.route is route
    check_valid_step(env, [0.0, 0.5, 0.0])


@FAST
@given(options=invalid_options)
def test_invalid_reset_options_are_value_errors(env, options):
    route = running(env).route
    with pytest.raises(ValueError, match=r"route|option"):
        env.reset(seed=0, options=options)
    assert env.route is route
    check_valid_step(env, [0.0, 0.5, 0.0])
