"""``OppositeVehicleTakingPriority``: at an unsignalised junction a crossing vehicle does not give
way to the ego.

Benchmark v2's ``S10``, kept for leaderboard-2.0-style suites (LB2.0's
``OppositeVehicleTakingPriority``); not an LB1.0 scenario: LB1.0's ``Scenario10`` is
:class:`~pcsg_bench.envs.scenarios.no_signal_junction_crossing_route.NoSignalJunctionCrossingRoute`,
which scripts nothing. See :mod:`~pcsg_bench.envs.scenarios.junction_runner` for the timing.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.junction_runner import JunctionRunner

__all__ = ["OppositeVehicleTakingPriority"]


class OppositeVehicleTakingPriority(JunctionRunner):
    """A priority violator from a side arm at an unsignalised junction of the route."""

    name = "OppositeVehicleTakingPriority"
    control = "unsignalised"
