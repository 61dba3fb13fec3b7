"""``PriorityAtJunction``: the ego gets a green light at the next junction (leaderboard 2.0).

scenario_runner ``green_traffic_light.py``: a support scenario of LB2.0's routes ("to let the ego
gather speed"). At the trigger the lights of the next junction are frozen, the ego's green and
every other red (``TrafficLightFreezer``), until the ego has left the junction
(``WaitEndIntersection``). A junction without lights cannot have it (LB2.0: "No traffic lights
found", the scenario is skipped).
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError

__all__ = ["PriorityAtJunction"]


class PriorityAtJunction(Scenario):
    """The ego's light at the next junction held green (LB2.0's ``PriorityAtJunction``)."""

    name = "PriorityAtJunction"
    fields = ("at",)

    def plan(self) -> None:
        route = self.route
        spans = route.junction_spans()
        k = self.next_junction()
        self.junction, self.arm, _conn = route.junctions[k]
        if self.town.junctions[self.junction].control != "signal":
            raise ScenarioSetupError(
                f"PriorityAtJunction at {self.at} m: the next junction has no traffic lights"
            )
        self.junction_start = float(route.dense_s[spans[k][0]])
        self.junction_end = float(route.dense_s[spans[k][1]])

    def start(self, progress) -> None:
        self.freeze_lights(self.junction, green=(self.arm,))

    def update(self, progress) -> None:
        if progress.s > self.junction_end:
            self.world.signals.release(self.junction, self.world.time)
            self.done = True
