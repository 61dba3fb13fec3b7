"""The built-in suites (registered on import).

* ``training``: 1000 seeded random routes of 200–600 m spread over the seven training towns
  (``town01-like/0000`` ...), for data collection and RL.
* ``training-scenarios``: the same 1000 routes with CARLA-style scenarios placed on them as on
  ``town05-long-like`` (obstacles, occluded pedestrians, cyclists, junction scenarios): the data
  TransFuser's models are trained on comes from routes with scenarios, and a model that never saw
  an obstacle or a pedestrian stepping out cannot learn to handle one.
* ``smoke``: two short routes in the held-out ``town05-like`` (a left turn at a signalised
  junction after a lane change, a right turn at a stop sign), for tests.
"""

from __future__ import annotations

from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.road.towns import TRAINING_TOWNS
from pcsg_bench.envs.suites.registry import register_suite
from pcsg_bench.envs.suites.suite import RouteSuite

__all__ = ["SMOKE_ROUTES"]


def _training_suite(n: int = 1000, with_scenarios: bool = False) -> RouteSuite:
    specs = []
    for i in range(n):
        town = TRAINING_TOWNS[i % len(TRAINING_TOWNS)]
        specs.append(
            RouteSpec(
                route_id=f"{town}/{i:04d}",
                town=town,
                seed=10_000 + i,
                min_length=200.0,
                max_length=600.0,
            )
        )
    if with_scenarios:
        return RouteSuite(
            "training-scenarios",
            f"the {n} routes of training, with scenarios as on town05-long-like",
            tuple(specs),
            with_scenarios=True,
        )
    return RouteSuite(
        "training",
        f"{n} seeded random routes (200-600 m) in the seven training towns",
        tuple(specs),
    )


SMOKE_ROUTES = (
    # Lane change to the inner lane, then a left turn at a signalised junction.
    RouteSpec(
        route_id="smoke/signal-left",
        town="town05-like",
        start=(28, 1, 1, 25.0),
        turns="L",
        end_s=110.0,
    ),
    # A right turn at a stop-controlled approach.
    RouteSpec(
        route_id="smoke/stop-right",
        town="town05-like",
        start=(6, 0, 1, 13.0),
        turns="R",
        end_s=110.0,
    ),
)

register_suite(_training_suite())
register_suite(_training_suite(with_scenarios=True))
register_suite(
    RouteSuite(
        "smoke", "two short routes in town05-like (signal, stop sign) for tests", SMOKE_ROUTES
    )
)
