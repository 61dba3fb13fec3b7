"""The built-in suites: ``training-scenarios`` is ``training`` with LB1.0's scenarios placed on
it; both run in LB1.0's background."""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.scenarios import LB1_SCENARIOS
from pcsg_bench.envs.suites import get_route, get_suite
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND


def test_training_scenarios_are_the_training_routes_with_scenarios() -> None:
    plain, with_scenarios = get_suite("training"), get_suite("training-scenarios")
    assert plain.route_ids == with_scenarios.route_ids and with_scenarios.with_scenarios
    kinds = set()
    for i in range(8):
        bare, placed = get_route(plain, i), get_route(with_scenarios, i)
        assert not bare.scenarios and placed.scenarios  # 200-600 m routes hold at least one
        np.testing.assert_array_equal(bare.dense, placed.dense)  # the same path
        kinds |= {sc["name"] for sc in placed.scenarios}
        assert get_route(with_scenarios, i) is placed  # placed once per process
    assert kinds <= set(LB1_SCENARIOS) and len(kinds) >= 5
    assert plain.background == with_scenarios.background == LB1_BACKGROUND


def test_smoke_keeps_the_full_world() -> None:
    # Pedestrians on: the world's own defaults (the LB2.0-style background).
    assert get_suite("smoke").background.pedestrian_density is None
