"""``NoSignalJunctionCrossingRoute`` (LB1.0 ``Scenario10``): nothing is scripted.

scenario_runner ``srunner/scenarios/junction_crossing_route.py`` (transfuser ``cvpr2021``):
"At routes, these scenarios are simplified, as they can be triggered making use of the
background activity. For unsignalized intersections, just wait until the ego_vehicle has left
the intersection." Its behaviour is ``WaitEndIntersection`` then ``DriveDistance(20)``: no actor
is spawned and no light or rule is changed, so the ego meets whatever background traffic crosses
the junction. It is kept as a scenario so that the suites list what LB1.0 sampled (its share
of the triggers is one the other types do not get).
"""

from __future__ import annotations

from pcsg_bench.envs.scenarios.base import Scenario

__all__ = ["NoSignalJunctionCrossingRoute"]


class NoSignalJunctionCrossingRoute(Scenario):
    """Background traffic at a junction, nothing scripted (LB1.0 ``Scenario10``)."""

    name = "NoSignalJunctionCrossingRoute"
    ids = ("Scenario10",)

    def update(self, progress) -> None:
        self.done = True  # WaitEndIntersection changes nothing in the world
