"""``OppositeVehicleTakingPriority``: at a junction without lights a crossing vehicle does not
give way to the ego (leaderboard 2.0).

scenario_runner ``opposite_vehicle_taking_priority.py`` ``OppositeVehicleTakingPriority``: an
adversary from the ego's ``direction`` crosses straight at 60 km/h, released 2.2 s before the ego
reaches the collision point. Not LB1.0's ``Scenario10``
(:class:`~pcsg_bench.envs.scenarios.no_signal_junction_crossing_route.NoSignalJunctionCrossingRoute`,
which scripts nothing). Geometry and timing: :mod:`~pcsg_bench.envs.scenarios.junction_runner`.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.junction_runner import JunctionRunner

__all__ = ["OppositeVehicleTakingPriority"]


class OppositeVehicleTakingPriority(JunctionRunner):
    """A priority violator at the next junction without lights."""

    name = "OppositeVehicleTakingPriority"
    control = "unsignalised"
