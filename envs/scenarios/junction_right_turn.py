"""``SignalizedJunctionRightTurn`` and ``NonSignalizedJunctionRightTurn``: the ego turns right
into a flow of traffic coming from its left (leaderboard 2.0).

scenario_runner ``signalized_junction_right_turn.py``: the flow comes straight from the rightmost
lane of the entry on the ego's left, from ``5 × flow_speed`` metres before the junction to
``3 × flow_speed`` metres past it, the way starting filled. Geometry, lights and life cycle:
:mod:`~pcsg_bench.envs.scenarios.junction_turn`.
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.junction_turn import JunctionTurn, left_of

__all__ = ["NonSignalizedJunctionRightTurn", "SignalizedJunctionRightTurn"]


class SignalizedJunctionRightTurn(JunctionTurn):
    """A right turn into traffic from the left at a signalised junction."""

    name = "SignalizedJunctionRightTurn"
    turn = "right"
    signalized = True
    source_factor = 5.0
    sink_factor = 3.0
    initial_actors = True

    def flow_arm(self, arm: str) -> str:
        return left_of(arm)


class NonSignalizedJunctionRightTurn(SignalizedJunctionRightTurn):
    """A right turn into traffic from the left at a junction without lights."""

    name = "NonSignalizedJunctionRightTurn"
    signalized = False
