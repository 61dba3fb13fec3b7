"""``OppositeVehicleRunningRedLight``: at a signalised junction a crossing vehicle runs its red
light into the ego's path (leaderboard 2.0).

scenario_runner ``opposite_vehicle_taking_priority.py`` ``OppositeVehicleRunningRedLight``: the
junction's lights are frozen, the ego's green and every other red, and an adversary from the
ego's ``direction`` crosses straight at 60 km/h, released 2.2 s before the ego reaches the
collision point. Geometry and timing: :mod:`~pcsg_bench.envs.scenarios.junction_runner`.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.junction_runner import JunctionRunner

__all__ = ["OppositeVehicleRunningRedLight"]


class OppositeVehicleRunningRedLight(JunctionRunner):
    """A red-light runner at the next (signalised) junction."""

    name = "OppositeVehicleRunningRedLight"
    control = "signal"
    freezes_lights = True
