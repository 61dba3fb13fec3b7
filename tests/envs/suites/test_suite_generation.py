"""Generated towns and suites: deterministic, buildable, in range, with valid scenarios."""

import pytest

from pcsg_bench.envs.road.routes import build_route
from pcsg_bench.envs.road.town import CONTROL_KINDS, build_town
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import LB1_SCENARIOS, validate_scenario
from pcsg_bench.envs.scenarios.placement import lb1_scenarios
from pcsg_bench.envs.suites.files import save_suite
from pcsg_bench.envs.suites.generation import generate_suite, random_town_spec, search_route
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND

# A small generated town (4x3 grid, 8 junctions): a two-route suite takes well under a second.
TOWN_SEED = 9
LENGTH = (150.0, 300.0)


@pytest.fixture(scope="module")
def generated():
    return generate_suite(TOWN_SEED, 2, LENGTH)


def test_random_town_spec_is_deterministic_and_seed_dependent():
    assert random_town_spec(5) == random_town_spec(5)
    assert random_town_spec(5).name == "gen-5"
    assert random_town_spec(5, name="mine").name == "mine"
    specs = {random_town_spec(s).to_dict().__repr__() for s in range(20)}
    assert len(specs) == 20


def test_random_town_specs_are_valid_and_varied():
    # Construction validates every parameter (TownSpec.__post_init__).
    specs = [random_town_spec(s) for s in range(300)]
    assert all(s.require_all_controls for s in specs)
    assert {s.ring_lanes for s in specs} == {1, 2}
    assert min(s.two_lane_fraction for s in specs) == 0.0
    assert max(s.two_lane_fraction for s in specs) > 0.7
    assert {s.columns for s in specs} == {4, 5, 6, 7} and {s.rows for s in specs} == {3, 4, 5, 6}
    assert all(max(s.columns, s.rows) - 1 <= 1200.0 / s.block_max + 1e-9 for s in specs)


# 60 and 92: small towns where the builder once gave a missing control to a town's only
# junction of another kind.
@pytest.mark.parametrize("seed", [*range(0, 31, 6), 60, 92])
def test_random_towns_build_with_every_control(seed):
    town = build_town(random_town_spec(seed))
    assert {j.control for j in town.junctions} == set(CONTROL_KINDS)


@pytest.mark.slow
def test_random_towns_build_for_many_seeds():
    for seed in range(100):
        town = build_town(random_town_spec(seed))
        assert {j.control for j in town.junctions} == set(CONTROL_KINDS), seed


def test_bad_seeds_and_names_are_rejected():
    with pytest.raises(ValueError, match="non-negative"):
        random_town_spec(-1)
    with pytest.raises(ValueError, match="town name"):
        random_town_spec(1, name="a b")


def test_generated_suite_routes_are_in_range_with_valid_scenarios(generated):
    assert generated.town == random_town_spec(TOWN_SEED)
    suite = generated.suite
    assert len(suite) == 2 and suite.name == "gen-9-2x150-300m"
    assert suite.route_ids == [f"{suite.name}/00", f"{suite.name}/01"]
    town = get_town(generated.town)
    for spec in suite.routes:
        assert spec.town == "gen-9" and spec.start is not None
        route = build_route(town, spec)
        assert LENGTH[0] <= route.length <= LENGTH[1]
        for sc in spec.scenarios:
            validate_scenario(sc, route, town)
            assert sc["name"] in LB1_SCENARIOS
        assert list(spec.scenarios) == lb1_scenarios(town, route)  # LB1.0's recipe
    assert any(spec.scenarios for spec in suite.routes)
    assert suite.background == LB1_BACKGROUND
    # Spread: the routes start on different roads.
    assert len({spec.start[0] for spec in suite.routes}) == len(suite)


def test_generate_suite_is_deterministic(generated, tmp_path):
    again = generate_suite(TOWN_SEED, 2, LENGTH)
    assert again == generated
    a = save_suite(tmp_path / "a.json", generated).read_bytes()
    b = save_suite(tmp_path / "b.json", again).read_bytes()
    assert a == b
    other = generate_suite(TOWN_SEED, 2, LENGTH, name="other", seed=1)
    assert other.suite.route_ids == ["other/00", "other/01"]
    assert [r.start for r in other.suite.routes] != [r.start for r in generated.suite.routes]


def test_generate_suite_rejects_bad_arguments():
    with pytest.raises(ValueError, match="shortest < longest"):
        generate_suite(TOWN_SEED, 2, (300.0, 150.0))
    with pytest.raises(ValueError, match="positive integer"):
        generate_suite(TOWN_SEED, 0, LENGTH)
    with pytest.raises(ValueError, match="suite name"):
        generate_suite(TOWN_SEED, 1, LENGTH, name="x/y")
    with pytest.raises(ValueError, match="no route of 10-30 m in town gen-9"):
        generate_suite(TOWN_SEED, 1, (10.0, 30.0))


def test_route_search():
    town = get_town(random_town_spec(TOWN_SEED))
    route = search_route(town, range(50), 200.0, 400.0, min_controls=2)
    assert route is not None and 200.0 <= route.length <= 400.0
    assert search_route(town, range(5), 5.0, 10.0) is None
