"""Leaderboard 2.0's scenarios on any route, at LB2.0's rate per kilometre.

LB2.0's routes place their scenarios by hand (``data/routes_training.xml``: 4629 scenarios of 38
types on 90 routes, 716.6 km along their trigger points, 6.5 per km, median gap 105 m). A route
here gets, per class that pcsg-bench simulates, a Poisson number of scenarios with LB2.0's mean
per km of that class (:data:`LB2_RATES`), each at a trigger drawn along the route where the class
can be built (:func:`~.registry.build_scenario` accepts it; a junction's scenario at most 60 m
before its junction) and its stretch does not overlap an earlier one's, with the parameter values LB2.0's routes use most (:data:`LB2_PARAMETERS`). The
classes not simulated yet are missing, not replaced: 3.3 scenarios per km are asked for, not
6.5 (``docs/metrics.md`` lists them). ``ControlLoss``, ``DynamicObjectCrossing`` and
``VehicleTurningRoute`` are LB1.0's versions (``Scenario1``, ``3``, ``4``).

Deterministic: the same town, route and seed give the same definitions.
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.town import Town
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.registry import build_scenario

__all__ = ["LB2_PARAMETERS", "LB2_RATES", "lb2_scenarios", "stretch"]

_KM = 716.6  # routes_training.xml: km along its routes' trigger points
#: Scenarios per km in LB2.0's training routes, of the classes simulated here (their count there
#: / 716.6 km), by the definition name used here.
LB2_RATES: dict[str, float] = {
    "Scenario1": 429 / _KM,  # ControlLoss
    "Scenario3": 351 / _KM,  # DynamicObjectCrossing
    "PriorityAtJunction": 237 / _KM,
    "OppositeVehicleRunningRedLight": 156 / _KM,
    "BlockedIntersection": 153 / _KM,
    "ConstructionObstacle": 123 / _KM,
    "Scenario4": 114 / _KM,  # VehicleTurningRoute
    "Accident": 111 / _KM,
    "PedestrianCrossing": 93 / _KM,
    "ParkedObstacle": 81 / _KM,
    "OppositeVehicleTakingPriority": 75 / _KM,
    "NonSignalizedJunctionRightTurn": 126 / _KM,
    "SignalizedJunctionLeftTurn": 123 / _KM,
    "SignalizedJunctionRightTurn": 120 / _KM,
    "NonSignalizedJunctionLeftTurn": 72 / _KM,
}
_FLOW = {"flow_speed": 10.0, "source_dist_interval": [15.0, 55.0]}
#: The most common parameter values of LB2.0's routes (``distance`` [m]; the junction turns'
#: flows run at 8-15 m/s with intervals of [10-20, 40-70] m there: 10 m/s, [15, 55] m here); a
#: class with a ``direction`` gets the first of right, left that can be built.
LB2_PARAMETERS: dict[str, dict] = {
    "Accident": {"distance": 100.0},
    "ConstructionObstacle": {"distance": 80.0},
    "ParkedObstacle": {"distance": 70.0},
    "SignalizedJunctionLeftTurn": _FLOW,
    "SignalizedJunctionRightTurn": _FLOW,
    "NonSignalizedJunctionLeftTurn": _FLOW,
    "NonSignalizedJunctionRightTurn": _FLOW,
}
_DIRECTED = (
    "Accident",
    "ConstructionObstacle",
    "ParkedObstacle",
    "OppositeVehicleRunningRedLight",
    "OppositeVehicleTakingPriority",
)
START_MARGIN = 20.0  # [m] no trigger closer to the route's start...
END_MARGIN = 60.0  # [m] ... or to its end
TRIGGER_ATTEMPTS = 50  # trigger positions tried per scenario before it is dropped
REACH = 40.0  # [m] the stretch of a scenario without an end of its own, after its trigger
#: [m] a junction's scenario is triggered at most this far before the junction (LB2.0's
#: routes put those triggers shortly before their junctions).
JUNCTION_LEAD = 60.0


def stretch(sc: Scenario) -> tuple[float, float]:
    """Route metres from a scenario's trigger to where it is over (its props, its junction)."""
    end = max(
        (
            getattr(sc, k)
            for k in ("end_s", "junction_end", "blocker_s", "collision_s")
            if isinstance(getattr(sc, k, None), float)
        ),
        default=sc.at + REACH,
    )
    return sc.at, max(end, sc.at + REACH)


def lb2_scenarios(town: Town, route: Route, seed: int) -> list[dict]:
    """LB2.0-style scenario definitions for ``route``, in route order.

    Args:
        town: The route's town.
        route: The route.
        seed: The draw's seed (a suite uses its route's seed).
    """
    rng = np.random.default_rng((seed, 0x1B2))
    km = route.length / 1000.0
    wanted = [name for name, rate in LB2_RATES.items() for _ in range(int(rng.poisson(rate * km)))]
    rng.shuffle(wanted)
    placed: list[tuple[Scenario, dict]] = []
    lo, hi = START_MARGIN, route.length - END_MARGIN
    for name in wanted:
        if hi <= lo:
            break
        for _attempt in range(TRIGGER_ATTEMPTS):
            at = round(float(rng.uniform(lo, hi)), 1)
            built = _build(name, at, route, town, [sc for sc, _spec in placed])
            if built is None:
                continue
            a, b = stretch(built[0])
            if all(b < s or a > e for s, e in (stretch(sc) for sc, _spec in placed)):
                placed.append(built)
                break
    return [spec for _sc, spec in sorted(placed, key=lambda p: p[1]["at"])]


def _build(name: str, at: float, route: Route, town: Town, before: list[Scenario]):
    """``(scenario, definition)`` of class ``name`` triggered at ``at``, or None where it cannot
    be built (for a class with a ``direction``, right first)."""
    footprints = [f for sc in before for f in sc.footprints()]
    directions = ("right", "left") if name in _DIRECTED else (None,)
    for direction in directions:
        spec = {"name": name, "at": at, **LB2_PARAMETERS.get(name, {})}
        if direction is not None:
            spec["direction"] = direction
        try:
            sc = build_scenario(spec, route, town, footprints)
        except ScenarioSetupError:
            continue
        if sc.subtype() == "none":
            continue
        start = getattr(sc, "junction_start", None)
        if start is not None and start - at > JUNCTION_LEAD:
            return None  # its junction is too far ahead of this trigger
        return sc, spec
    return None
