"""LB2.0-style placement: deterministic, every definition buildable where it stands, stretches
apart, and about LB2.0's rate per km of the classes simulated."""

from __future__ import annotations

import itertools

from pcsg_bench.envs.road.routes import build_route
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import build_scenario
from pcsg_bench.envs.scenarios.placement_lb2 import LB2_RATES, lb2_scenarios, stretch
from pcsg_bench.envs.suites import get_suite


def _routes():
    for spec in get_suite("town05-long-like").routes:
        town = get_town(spec.town)
        yield town, build_route(town, spec)


def test_the_same_seed_places_the_same_scenarios_and_another_seed_others():
    town, route = next(iter(_routes()))
    assert lb2_scenarios(town, route, 3) == lb2_scenarios(town, route, 3)
    draws = {str(lb2_scenarios(town, route, s)) for s in range(6)}
    assert len(draws) > 1


def test_every_definition_builds_and_their_stretches_do_not_overlap():
    count, km = 0, 0.0
    for k, (town, route) in enumerate(_routes()):
        specs = lb2_scenarios(town, route, k)
        built = [build_scenario(s, route, town) for s in specs]
        stretches = [stretch(sc) for sc in built]
        assert all(b[0] > a[1] for a, b in itertools.pairwise(stretches))
        assert [s["at"] for s in specs] == sorted(s["at"] for s in specs)
        count += len(specs)
        km += route.length / 1000.0
    # LB2.0's rate of these classes is 3.3 / km; some draws find no place to be built.
    assert 0.5 * sum(LB2_RATES.values()) < count / km <= 1.3 * sum(LB2_RATES.values())
