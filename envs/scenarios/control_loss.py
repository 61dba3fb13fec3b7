"""``ControlLoss`` (LB1.0 ``Scenario1``): three flat pieces of dirt debris on the ego's lane.

scenario_runner ``srunner/scenarios/control_loss.py`` (the copy in autonomousvision/transfuser,
branch ``cvpr2021``): ``_distance = [14, 48, 74]`` m and ``_dist_prop = [d - 2 for d in
_distance]``, so the three ``static.prop.dirtdebris01`` props stand 12, 46 and 72 m along the
lane from the trigger's waypoint (``get_location_in_distance_from_wp``: one-metre steps, stopping
where the lane enters a junction), with ``set_simulate_physics(False)``. The scenario's steering
and throttle noise (``ChangeNoiseParameters``) is applied by its ``change_control``, which the
leaderboard never calls: nothing reaches the agent's controls, and nothing blocks the lane. What
is left is a test of perception: flat debris on the road that must be driven over, not braked for.

The debris is a flat prop (:meth:`~pcsg_bench.envs.world.World.add_flat_prop`): drawn by the camera and in both
segmentations (class "other", as road markings), below the LiDAR's ground split, never touched.
Props that would spawn into each other (all three clamped at a junction's entry) make the
scenario fail to build, as CARLA's spawn of the second prop fails there.
"""

from __future__ import annotations

from pcsg_bench.envs.actors.contacts import Footprint
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import along_lane, blocked

__all__ = ["DEBRIS_DISTANCES", "DEBRIS_SIZE", "ControlLoss"]

#: Where the props stand along the lane from the trigger's waypoint [m] (``_dist_prop``).
DEBRIS_DISTANCES = (12.0, 46.0, 72.0)
#: ``static.prop.dirtdebris01``: length, width, height [m]. The asset's extent is not in the
#: sources; a flat patch about a lane wide is assumed.
DEBRIS_SIZE = (2.4, 2.4, 0.05)


class ControlLoss(Scenario):
    """Three flat debris props on the lane ahead of the trigger (LB1.0 ``Scenario1``)."""

    name = "ControlLoss"
    ids = ("Scenario1",)

    def plan(self) -> None:
        ref = self.reference()
        if self.town.lane_info[ref.lane].kind == "connector":
            # A waypoint in a junction ends the walk before it starts (stop_at_junction): the
            # three props coincide there, and the second cannot spawn.
            self.points = [ref] * len(DEBRIS_DISTANCES)
        else:
            self.points = [along_lane(self.town, ref, d) for d in DEBRIS_DISTANCES]
        placed: list[Footprint] = list(self.others)
        for fp in self.footprints():
            if blocked(self.town, fp, placed):
                raise ScenarioSetupError(
                    "ControlLoss: a debris prop would spawn into another prop (the lane enters "
                    "a junction before the props' distances, or another scenario's debris)"
                )
            placed.append(fp)

    def footprints(self) -> list[Footprint]:
        length, width, _height = DEBRIS_SIZE
        return [Footprint(p.x, p.y, p.heading, 0.5 * length, 0.5 * width) for p in self.points]

    def setup(self, world) -> None:
        super().setup(world)
        length, width, height = DEBRIS_SIZE
        self.actors = [
            world.add_flat_prop(p.x, p.y, p.heading, length, width, height) for p in self.points
        ]

    def update(self, progress) -> None:
        self.done = True  # nothing happens at the trigger: the props lie there from the start
