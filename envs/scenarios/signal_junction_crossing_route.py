"""``SignalJunctionCrossingRoute`` (LB1.0 ``Scenario7``, ``Scenario8``, ``Scenario9``): the
lights of the ego's next junction are taken over so that crossing traffic runs into its path.

scenario_runner ``srunner/scenarios/junction_crossing_route.py`` and the
``TrafficLightManipulator`` of ``srunner/scenariomanager/scenarioatomics/atomic_behaviors.py``
(transfuser ``cvpr2021``). No scripted actor: the conflict comes from the background traffic.

1. At the trigger, the light of the ego's next junction (``get_next_traffic_light``) and its
   group are annotated (``ref``: the ego's approach; ``left``, ``right``, ``opposite``); the
   approach to be opened is the first of the subtype's list that exists
   (``SUBTYPE_CONFIG_TRANSLATION``); the ego's approach turns green, all others red, frozen.
2. When the ego is within ``TRIGGER_DISTANCE`` = 10 m of the junction's entry (straight-line,
   from its centre), its light turns yellow (``YELLOW_TIME`` = 2 s); should it move away
   instead (farther than its first distance + 1 m), the junction is given back.
3. Then the ego's light is red and the chosen approach's green, for ``RED_TIME`` = 1.5 s +
   ``DIST_TO_WAITING_TIME`` = 0.04 s per metre between the two lights.
4. Then the ego's light turns green *with the chosen approach still green*.
5. Once the ego has entered and left a junction, the lights go back to their cycle.

The subtype is the route's movement at that junction (``get_scenario_type``): ``S7left``,
``S7right``, ``S7opposite`` (straight); ``S8left`` and ``S9right`` only where the route turns
that way. Where the next junction has no lights, CARLA would take over the light nearest to the
lane's end (another junction's); here nothing happens (listed in docs/metrics.md).
"""

from __future__ import annotations

import math

from pcsg_bench.envs.road.routes import RouteOption
from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE
from pcsg_bench.envs.scenarios.base import Scenario, ScenarioSetupError
from pcsg_bench.envs.scenarios.geometry import next_turn

__all__ = ["SUBTYPE_CONFIGURATIONS", "SignalJunctionCrossingRoute"]

RED_TIME = 1.5  # [s] shortest red for the ego while the chosen approach goes
YELLOW_TIME = 2.0  # [s] the ego's yellow
TRIGGER_DISTANCE = 10.0  # [m] the ego's light turns yellow this close to the junction's entry
DIST_TO_WAITING_TIME = 0.04  # [s/m] longer red at larger junctions
ABORT_MARGIN = 1.0  # [m] moving this much farther than at first gives the junction back
MAX_LANES_AHEAD = 8  # lanes followed ahead of the ego looking for the next stop line

#: Per subtype, the approaches that may be opened, in order of preference.
SUBTYPE_CONFIGURATIONS = {
    "S7left": ("left", "opposite", "right"),
    "S7right": ("left", "opposite"),
    "S7opposite": ("right", "left", "opposite"),
    "S8left": ("opposite",),
    "S9right": ("left", "opposite"),
}
_SUBTYPES = {
    "Scenario7": {
        RouteOption.LEFT: "S7left",
        RouteOption.RIGHT: "S7right",
        RouteOption.STRAIGHT: "S7opposite",
    },
    "Scenario8": {RouteOption.LEFT: "S8left"},
    "Scenario9": {RouteOption.RIGHT: "S9right"},
}


def annotate(arm: str, arms) -> dict[str, str]:
    """The junction's approaches relative to the ego's (``annotate_trafficlight_in_group``)."""
    right = CCW_NEXT[arm]  # traffic from the ego's right
    names = {"ref": arm, "right": right, "opposite": OPPOSITE[arm], "left": OPPOSITE[right]}
    return {k: v for k, v in names.items() if v in arms}


class SignalJunctionCrossingRoute(Scenario):
    """The ego's junction lights manipulated against it (LB1.0 ``Scenario7``/``8``/``9``)."""

    name = "SignalJunctionCrossingRoute"
    ids = ("Scenario7", "Scenario8", "Scenario9")

    @classmethod
    def subtype_at(cls, route, at: float, name: str) -> str:
        return _SUBTYPES[name].get(next_turn(route, at), "none")

    def plan(self) -> None:
        if self.subtype() == "none":
            raise ScenarioSetupError(
                f"{self.spec['name']}: the route's next junction is not a "
                f"{'left turn' if self.spec['name'] == 'Scenario8' else 'right turn'}"
            )

    def start(self, progress) -> None:
        self.step = 1
        self.junction = None
        self.first_distance: float | None = None
        self.since = 0.0

    def update(self, progress) -> None:
        world = self.world
        t = world.time
        if self.step == 1:
            self._set_up()
        elif self.step == 2:
            d = self._distance_to_entry()
            if self.first_distance is None:
                self.first_distance = d
            if d > self.first_distance + ABORT_MARGIN:
                self._finish()
            elif d < TRIGGER_DISTANCE:
                self._set({"ref": YELLOW})
                self.step, self.since = 3, t
        elif self.step == 3 and t - self.since >= YELLOW_TIME - 1e-9:
            self._set({"ref": RED, self.configuration: GREEN})
            self.step, self.since = 4, t
        elif self.step == 4 and t - self.since >= self.waiting_time - 1e-9:
            self._set({"ref": GREEN, self.configuration: GREEN})
            self.step, self.inside = 5, False
        elif self.step == 5:
            x, y = world.ego.position
            inside = self.town.junctions[self.junction].contains(float(x), float(y))
            if inside:
                self.inside = True
            elif self.inside:
                self._finish()

    def _set_up(self) -> None:
        """Step 1: the next junction's lights, the approach to open, the ego's green."""
        lane = self._approach_lane()
        if lane is None:
            return  # in a junction (or off the lanes): CARLA finds no light and retries
        j, arm = self.town.lane_info[lane].ends_at
        junction = self.town.junctions[j]
        if junction.control != "signal":
            self.done = True  # no lights ahead (see the module's note)
            return
        names = annotate(arm, junction.arms)
        choice = next((c for c in SUBTYPE_CONFIGURATIONS[self.subtype()] if c in names), None)
        if choice is None:
            self.done = True  # this junction has none of the approaches the subtype opens
            return
        self.junction, self.names, self.configuration = j, names, choice
        a, b = junction.arms[arm].stop_line.mean(axis=0), junction.arms[names[choice]].stop_line
        gap = math.dist(a, b.mean(axis=0))
        self.waiting_time = RED_TIME + DIST_TO_WAITING_TIME * gap
        # Where the ego's lane enters the junction (its first junction waypoint).
        x, y, _h = self.town.table.pose(lane, float(self.town.table.length[lane]))
        self.entry = (x, y)
        self._set({"ref": GREEN})
        self.step = 2

    def _approach_lane(self) -> int | None:
        """The lane of the ego's that ends at the next junction's stop line (``None`` inside a
        junction or off the lanes)."""
        hit = self.world.ego_lane()
        if hit is None:
            return None
        info = self.town.lane_info
        lane = hit.lane
        for _ in range(MAX_LANES_AHEAD):
            li = info[lane]
            if li.ends_at is not None:
                return lane
            if li.kind == "connector" or not li.successors:
                return None
            lane = li.successors[0]
        return None

    def _distance_to_entry(self) -> float:
        x, y = self.world.ego.position
        return math.hypot(float(x) - self.entry[0], float(y) - self.entry[1])

    def _set(self, states: dict[str, int]) -> None:
        """Every approach of the junction red but those named (``update_light_states``)."""
        arms = {self.names[k]: v for k, v in states.items()}
        self.world.signals.override(self.junction, arms, self.world.time)

    def _finish(self) -> None:
        self.world.signals.release(self.junction, self.world.time)
        self.done = True
