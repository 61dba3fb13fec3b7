"""Route scenarios: one module per scenario class, as scenario_runner has them.

LB1.0 (``ScenarioN`` ids, the classes TransFuser's Town05 routes use): :mod:`.control_loss`,
:mod:`.dynamic_object_crossing`, :mod:`.vehicle_turning_route`,
:mod:`.signal_junction_crossing_route`, :mod:`.no_signal_junction_crossing_route`. Leaderboard
2.0's, by their class names: :mod:`.accident`, :mod:`.construction_obstacle`,
:mod:`.parked_obstacle` (what they share: :mod:`.lane_obstacle`), :mod:`.blocked_intersection`,
:mod:`.pedestrian_crossing`, :mod:`.priority_at_junction`, :mod:`.junction_left_turn`,
:mod:`.junction_right_turn` (:mod:`.junction_turn`, :mod:`.actor_flow`),
:mod:`.opposite_vehicle_running_red_light`, :mod:`.opposite_vehicle_taking_priority`
(:mod:`.junction_runner`). :mod:`.registry` maps names to classes,
:mod:`.runner` plays a route's scenarios, :mod:`.placement` places LB1.0's on any route.
"""

from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.registry import (
    LB1_SCENARIOS,
    NUMBER_CLASS_TRANSLATION,
    SCENARIO_NAMES,
    build_scenario,
    class_of,
    scenario_class,
    validate_scenario,
)
from pcsg_bench.envs.scenarios.runner import ScenarioRunner, attach_scenarios

__all__ = [
    "LB1_SCENARIOS",
    "NUMBER_CLASS_TRANSLATION",
    "SCENARIO_NAMES",
    "Scenario",
    "ScenarioRunner",
    "ScenarioSetupError",
    "attach_scenarios",
    "build_scenario",
    "class_of",
    "scenario_class",
    "validate_scenario",
]
