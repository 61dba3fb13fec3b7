"""Town registry: towns registered by name are found like the named ones."""

import pytest

from pcsg_bench.envs.road.routes import RouteSpec, build_route
from pcsg_bench.envs.road.town import TownSpec
from pcsg_bench.envs.road.towns import TOWN_SPECS, get_town, get_town_spec, register_town


def _spec(name: str, seed: int = 3) -> TownSpec:
    return TownSpec(name=name, seed=seed, columns=4, rows=3, removed_fraction=0.0)


def test_registered_town_is_found_by_name():
    spec = _spec("test-registered-a")
    register_town(spec)
    assert get_town_spec("test-registered-a") is spec
    town = get_town("test-registered-a")
    assert town.name == "test-registered-a" and town is get_town(spec)
    route = build_route(town, RouteSpec("r", "test-registered-a", seed=1, min_length=150.0))
    assert route.town == "test-registered-a"


def test_reregistering_the_same_spec_is_fine_a_different_one_is_not():
    register_town(_spec("test-registered-b"))
    register_town(_spec("test-registered-b"))  # equal spec: nothing happens
    with pytest.raises(ValueError, match="different town named 'test-registered-b'"):
        register_town(_spec("test-registered-b", seed=4))
    register_town(_spec("test-registered-b", seed=4), overwrite=True)
    assert get_town_spec("test-registered-b").seed == 4


def test_named_towns_cannot_be_replaced():
    register_town(TOWN_SPECS["town05-like"])  # the same spec: fine
    other = TownSpec(
        **{**TOWN_SPECS["town05-like"].to_dict(), "seed": 1, "control_weights": (1, 0, 0, 0, 0)}
    )
    for overwrite in (False, True):
        with pytest.raises(ValueError, match="named town"):
            register_town(other, overwrite=overwrite)
    assert get_town_spec("town05-like") is TOWN_SPECS["town05-like"]


def test_unknown_town_lists_registered_ones():
    register_town(_spec("test-registered-c"))
    with pytest.raises(ValueError, match="test-registered-c"):
        get_town_spec("no-such-town")
