"""The built-in suites: ``training-scenarios`` is ``training`` with scenarios placed on it."""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.actors.scenarios import SCENARIO_TYPES
from pcsg_bench.envs.suites import get_route, get_suite


def test_training_scenarios_are_the_training_routes_with_scenarios() -> None:
    plain, with_scenarios = get_suite("training"), get_suite("training-scenarios")
    assert plain.route_ids == with_scenarios.route_ids and with_scenarios.with_scenarios
    kinds = set()
    for i in range(8):
        bare, placed = get_route(plain, i), get_route(with_scenarios, i)
        assert not bare.scenarios and placed.scenarios  # 200-600 m routes hold at least one
        np.testing.assert_array_equal(bare.dense, placed.dense)  # the same path
        kinds |= {sc["type"] for sc in placed.scenarios}
        assert get_route(with_scenarios, i) is placed  # placed once per process
    assert kinds <= set(SCENARIO_TYPES) and len(kinds) >= 3
