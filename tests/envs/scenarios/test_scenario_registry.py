"""Scenario names and definitions: LB1.0's ids, the kept classes, checked definitions."""

import pytest

from pcsg_bench.envs.scenarios import (
    LB1_SCENARIOS,
    NUMBER_CLASS_TRANSLATION,
    SCENARIO_NAMES,
    scenario_class,
    validate_scenario,
)
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, scenario_env


def test_lb1_ids_map_to_scenario_runner_classes():
    assert LB1_SCENARIOS == (
        "Scenario1",
        "Scenario3",
        "Scenario4",
        "Scenario7",
        "Scenario8",
        "Scenario9",
        "Scenario10",
    )
    names = {k: cls.name for k, cls in NUMBER_CLASS_TRANSLATION.items()}
    assert names == {
        "Scenario1": "ControlLoss",
        "Scenario3": "DynamicObjectCrossing",
        "Scenario4": "VehicleTurningRoute",
        "Scenario7": "SignalJunctionCrossingRoute",
        "Scenario8": "SignalJunctionCrossingRoute",
        "Scenario9": "SignalJunctionCrossingRoute",
        "Scenario10": "NoSignalJunctionCrossingRoute",
    }
    assert all(k in cls.ids for k, cls in NUMBER_CLASS_TRANSLATION.items())
    assert set(SCENARIO_NAMES) - set(LB1_SCENARIOS) == {
        "Accident",
        "BlockedIntersection",
        "ConstructionObstacle",
        "ParkedObstacle",
        "PedestrianCrossing",
        "PriorityAtJunction",
        "SignalizedJunctionLeftTurn",
        "SignalizedJunctionRightTurn",
        "NonSignalizedJunctionLeftTurn",
        "NonSignalizedJunctionRightTurn",
        "OppositeVehicleRunningRedLight",
        "OppositeVehicleTakingPriority",
    }


def test_bad_definitions_are_refused_with_one_line():
    town = tiny_town("signal")
    route = approach_route(town)
    cases = [
        ({"name": "Scenario99", "at": 5.0}, "unknown scenario 'Scenario99'"),
        ({"type": "S3", "at": 5.0}, "benchmark-v2 definition"),
        ({"name": "Scenario3"}, "needs 'at'"),
        ({"name": "Scenario3", "at": 1e6}, "needs 'at'"),
        ({"name": "Scenario3", "at": 5.0, "speed": 3}, "unknown fields"),
        ({"name": "Scenario3", "at": 5.0, "trigger": [0.0, 0.0]}, "could never fire"),
        ("Scenario3", "must be an object"),
    ]
    for spec, message in cases:
        with pytest.raises(ValueError, match=message):
            validate_scenario(spec, route, town)
    with pytest.raises(ValueError, match="valid names"):
        scenario_class(None)


def test_scenarios_trigger_on_position_not_time():
    env = scenario_env([{"name": name, "at": 30.0} for name in ("Scenario3", "Scenario7")])
    for _ in range(600):  # a minute standing still before the triggers
        env.step([0.0, 0.0, 1.0])
    assert not any(sc.triggered for sc in env.world.scenarios.scenarios)
