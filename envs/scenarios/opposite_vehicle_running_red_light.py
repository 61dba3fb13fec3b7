"""``OppositeVehicleRunningRedLight``: cross traffic runs its red light into the ego's path.

Benchmark v2's ``S7``/``S8``/``S9`` (``movement`` straight / left / right), kept for
leaderboard-2.0-style suites (LB2.0's ``OppositeVehicleRunningRedLight``); not an LB1.0
scenario: LB1.0's ``Scenario7``-``9`` is
:class:`~pcsg_bench.envs.scenarios.signal_junction_crossing_route.SignalJunctionCrossingRoute`.
See :mod:`~pcsg_bench.envs.scenarios.junction_runner` for the timing.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.junction_runner import JunctionRunner

__all__ = ["MOVEMENTS", "OppositeVehicleRunningRedLight"]

MOVEMENTS = ("straight", "left", "right")


class OppositeVehicleRunningRedLight(JunctionRunner):
    """A red-light runner at a signalised junction of the route."""

    name = "OppositeVehicleRunningRedLight"
    fields = ("junction", "movement", "speed", "lead")
    required = ("junction", "movement")
    control = "signal"

    def plan(self) -> None:
        move = self.spec.get("movement")
        if move not in MOVEMENTS:
            raise ValueError(f"{self.name}: 'movement' must be one of {MOVEMENTS}, got {move!r}")
        self.move = move
        super().plan()

    def subtype(self) -> str:
        return str(self.spec["movement"])
