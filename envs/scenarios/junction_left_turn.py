"""``SignalizedJunctionLeftTurn`` and ``NonSignalizedJunctionLeftTurn``: the ego turns left across
a flow of oncoming traffic (leaderboard 2.0).

scenario_runner ``signalized_junction_left_turn.py``: the flow comes straight from the opposite
entry, from ``4 × flow_speed`` metres before the junction to ``2.5 × flow_speed`` metres past it,
starting empty. Geometry, lights and life cycle: :mod:`~pcsg_bench.envs.scenarios.junction_turn`.
"""

from __future__ import annotations

from pcsg_bench.envs.road.town import OPPOSITE
from pcsg_bench.envs.scenarios.junction_turn import JunctionTurn

__all__ = ["NonSignalizedJunctionLeftTurn", "SignalizedJunctionLeftTurn"]


class SignalizedJunctionLeftTurn(JunctionTurn):
    """A left turn across oncoming traffic at a signalised junction."""

    name = "SignalizedJunctionLeftTurn"
    turn = "left"
    signalized = True
    source_factor = 4.0
    sink_factor = 2.5

    def flow_arm(self, arm: str) -> str:
        return OPPOSITE[arm]


class NonSignalizedJunctionLeftTurn(SignalizedJunctionLeftTurn):
    """A left turn across oncoming traffic at a junction without lights."""

    name = "NonSignalizedJunctionLeftTurn"
    signalized = False
