"""Routes: dense path, sparse goals, road options, random routes, suites."""

import json

import numpy as np
import pytest

from pcsg_bench.envs.road.routes import RouteOption, RouteSpec, build_route
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.suites import RouteSuite, get_route, get_suite, register_suite


def test_dense_path_is_one_metre_apart_and_continuous():
    route = get_route("smoke", "smoke/signal-left")
    steps = np.linalg.norm(np.diff(route.dense, axis=0), axis=1)
    assert np.all(steps[:-1] == pytest.approx(1.0, abs=0.02))
    assert steps[-1] <= 1.0 + 1e-9
    assert route.length == pytest.approx(route.dense_s[-1])
    assert 150.0 < route.length < 300.0


def test_sparse_goals_follow_lb10_downsampling():
    route = get_route("smoke", "smoke/signal-left")
    idx = route.sparse_index
    assert idx[0] == 0 and idx[-1] == len(route.dense) - 1
    # A goal at every road-option change...
    changes = np.flatnonzero(np.diff(route.dense_option) != 0) + 1
    assert set(changes) <= set(idx)
    # ...and never more than 50 m between goals.
    gaps = np.diff(route.dense_s[idx])
    assert gaps.max() <= 51.0
    options = set(route.dense_option.tolist())
    assert {RouteOption.LANEFOLLOW, RouteOption.CHANGELANELEFT, RouteOption.LEFT} <= options


def test_stop_route_turns_right_at_a_stop_sign():
    route = get_route("smoke", "smoke/stop-right")
    town = get_town("town05-like")
    ((j, arm, conn),) = route.junctions
    assert town.junctions[j].arms[arm].stop_controlled
    assert town.lane_info[conn].movement == "right"
    assert RouteOption.RIGHT in route.sparse_option


def test_random_routes_are_deterministic_and_within_length():
    town = get_town("town01-like")
    spec = RouteSpec("r", "town01-like", seed=42, min_length=300.0, max_length=700.0)
    a, b = build_route(town, spec), build_route(town, spec)
    np.testing.assert_array_equal(a.dense, b.dense)
    assert 270.0 <= a.length <= 770.0
    c = build_route(
        town, RouteSpec("r", "town01-like", seed=43, min_length=300.0, max_length=700.0)
    )
    assert not np.array_equal(a.dense[:10], c.dense[:10]) or a.length != c.length


def test_bad_route_specs():
    town = get_town("town05-like")
    with pytest.raises(ValueError, match="exactly one"):
        RouteSpec("x", "town05-like")
    with pytest.raises(ValueError, match="L, R and S"):
        RouteSpec("x", "town05-like", start=(0, 0, 0, 5.0), turns="X")
    with pytest.raises(ValueError, match="not town05-like"):
        build_route(town, RouteSpec("x", "town01-like", seed=1))
    with pytest.raises(ValueError, match="does not exist"):
        build_route(town, RouteSpec("x", "town05-like", start=(9999, 0, 0, 5.0), turns="S"))


def test_suites_registry():
    training = get_suite("training")
    assert len(training) == 1000 and len(training.towns) == 7
    assert "town05-like" not in training.towns
    smoke = get_suite("smoke")
    assert smoke.route_ids == ["smoke/signal-left", "smoke/stop-right"] and smoke.towns == [
        "town05-like"
    ]
    register_suite(RouteSuite("test-suite", "one route", (smoke.routes[0],)), overwrite=True)
    assert get_suite("test-suite").spec(0) is smoke.routes[0]
    with pytest.raises(ValueError, match="already registered"):
        register_suite(RouteSuite("smoke", "dup", (smoke.routes[0],)))
    with pytest.raises(ValueError, match="out of range"):
        smoke.spec(5)


def test_route_spec_dict_round_trip():
    specs = [*get_suite("town05-long-like").routes, *get_suite("training").routes[:3]]
    for spec in specs:
        again = RouteSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
        assert again == spec
        assert again.start is None or isinstance(again.start, tuple)
    with pytest.raises(ValueError, match="unknown keys"):
        RouteSpec.from_dict({"route_id": "a", "town": "t", "seed": 1, "lenght": 3})
    with pytest.raises(ValueError, match="'start' must be"):
        RouteSpec.from_dict({"route_id": "a", "town": "t", "start": [1, 0, 0]})
    with pytest.raises(ValueError, match="give exactly one of start"):
        RouteSpec.from_dict({"route_id": "a", "town": "t"})
