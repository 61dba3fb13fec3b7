"""The built-in suites (registered on import).

* ``training``: 1000 seeded random routes of 200–600 m spread over the seven training towns
  (``town01-like/0000`` ...), for data collection and RL, in LB1.0's background (no
  pedestrians).
* ``training-scenarios``: the same 1000 routes with LB1.0's scenarios placed on them as on
  ``town05-long-like`` (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`): the data
  TransFuser's models are trained on comes from routes with scenarios, and a model that never saw
  a walker stepping out or debris on the road cannot learn to handle one.
* ``smoke``: two short routes in the held-out ``town05-like`` (a left turn at a signalised
  junction after a lane change, a right turn at a stop sign), for tests, in the full world's
  default background (pedestrians on).
"""

from __future__ import annotations

from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.road.towns import TRAINING_TOWNS
from pcsg_bench.envs.suites.registry import register_suite
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND, RouteSuite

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
            f"the {n} routes of training, with LB1.0 scenarios as on town05-long-like",
            tuple(specs),
            with_scenarios=True,
            background=LB1_BACKGROUND,
        )
    return RouteSuite(
        "training",
        f"{n} seeded random routes (200-600 m) in the seven training towns",
        tuple(specs),
        background=LB1_BACKGROUND,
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
