"""Scenario names: LB1.0's ``ScenarioN`` ids and the class names of the other classes.

LB1.0 maps its scenario numbers to scenario_runner classes in ``route_scenario.py``
(``NUMBER_CLASS_TRANSLATION``); the types TransFuser's routes use are 1, 3, 4, 7, 8, 9 and 10
(``tools/generate_scenarios.py`` drops 2, 5 and 6: "lane changing scenarios since expert is not
configured for it"). The classes kept for leaderboard-2.0-style suites are named by their class.
Adding a scenario is adding a module with a :class:`~pcsg_bench.envs.scenarios.base.Scenario`
subclass and listing it here.
"""

from __future__ import annotations

from collections.abc import Sequence

from pcsg_bench.envs.actors.contacts import Footprint
from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.town import Town
from pcsg_bench.envs.scenarios.accident import Accident
from pcsg_bench.envs.scenarios.base import Scenario
from pcsg_bench.envs.scenarios.blocked_intersection import BlockedIntersection
from pcsg_bench.envs.scenarios.construction_obstacle import ConstructionObstacle
from pcsg_bench.envs.scenarios.control_loss import ControlLoss
from pcsg_bench.envs.scenarios.dynamic_object_crossing import DynamicObjectCrossing
from pcsg_bench.envs.scenarios.junction_left_turn import (
    NonSignalizedJunctionLeftTurn,
    SignalizedJunctionLeftTurn,
)
from pcsg_bench.envs.scenarios.junction_right_turn import (
    NonSignalizedJunctionRightTurn,
    SignalizedJunctionRightTurn,
)
from pcsg_bench.envs.scenarios.no_signal_junction_crossing_route import (
    NoSignalJunctionCrossingRoute,
)
from pcsg_bench.envs.scenarios.opposite_vehicle_running_red_light import (
    OppositeVehicleRunningRedLight,
)
from pcsg_bench.envs.scenarios.opposite_vehicle_taking_priority import (
    OppositeVehicleTakingPriority,
)
from pcsg_bench.envs.scenarios.parked_obstacle import ParkedObstacle
from pcsg_bench.envs.scenarios.pedestrian_crossing import PedestrianCrossing
from pcsg_bench.envs.scenarios.priority_at_junction import PriorityAtJunction
from pcsg_bench.envs.scenarios.signal_junction_crossing_route import SignalJunctionCrossingRoute
from pcsg_bench.envs.scenarios.vehicle_turning_route import VehicleTurningRoute

__all__ = [
    "LB1_SCENARIOS",
    "NUMBER_CLASS_TRANSLATION",
    "SCENARIO_NAMES",
    "build_scenario",
    "class_of",
    "scenario_class",
    "validate_scenario",
]

#: LB1.0's scenario ids and their classes (``route_scenario.py``), the types TransFuser uses.
NUMBER_CLASS_TRANSLATION: dict[str, type[Scenario]] = {
    "Scenario1": ControlLoss,
    "Scenario3": DynamicObjectCrossing,
    "Scenario4": VehicleTurningRoute,
    "Scenario7": SignalJunctionCrossingRoute,
    "Scenario8": SignalJunctionCrossingRoute,
    "Scenario9": SignalJunctionCrossingRoute,
    "Scenario10": NoSignalJunctionCrossingRoute,
}
LB1_SCENARIOS: tuple[str, ...] = tuple(NUMBER_CLASS_TRANSLATION)
_OTHERS: dict[str, type[Scenario]] = {
    cls.name: cls
    for cls in (
        Accident,
        ConstructionObstacle,
        ParkedObstacle,
        BlockedIntersection,
        PedestrianCrossing,
        PriorityAtJunction,
        SignalizedJunctionLeftTurn,
        SignalizedJunctionRightTurn,
        NonSignalizedJunctionLeftTurn,
        NonSignalizedJunctionRightTurn,
        OppositeVehicleRunningRedLight,
        OppositeVehicleTakingPriority,
    )
}
#: Every name a scenario definition may carry.
SCENARIO_NAMES: tuple[str, ...] = (*LB1_SCENARIOS, *_OTHERS)


def scenario_class(name: object) -> type[Scenario]:
    """The class that plays a scenario name.

    Raises:
        ValueError: An unknown name (the message lists the valid ones).
    """
    cls = NUMBER_CLASS_TRANSLATION.get(name) or _OTHERS.get(name)  # type: ignore[arg-type]
    if cls is None:
        raise ValueError(f"unknown scenario {name!r}; valid names: {list(SCENARIO_NAMES)}")
    return cls


def build_scenario(
    spec: dict, route: Route, town: Town, others: Sequence[Footprint] = ()
) -> Scenario:
    """The scenario of a definition on its route.

    Raises:
        ValueError: A bad definition.
        ScenarioSetupError: It cannot be built there (a ``ValueError`` too).
    """
    return class_of(spec)(spec, route, town, others)


def class_of(spec: object) -> type[Scenario]:
    """The class of a scenario definition (by its ``name``).

    Raises:
        ValueError: Not a dict, a benchmark-v2 definition (``type``) or an unknown name.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"a scenario must be an object with a 'name', got {spec!r}")
    if "type" in spec and "name" not in spec:
        raise ValueError(
            f"scenario {spec!r} is a benchmark-v2 definition ('type'); v3 names scenarios by "
            "LB1.0 id or class ('name'): regenerate the suite (pcsg-bench suite generate)"
        )
    return scenario_class(spec.get("name"))


def validate_scenario(spec: dict, route: Route, town: Town) -> None:
    """Check a scenario definition against its route (it must be buildable there).

    Raises:
        ValueError: A bad definition, or one that cannot be built on this route.
    """
    build_scenario(spec, route, town)
