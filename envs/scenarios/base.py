"""What every scenario class shares: its definition, its trigger, its life cycle.

A scenario is a definition attached to a route (a plain dict in the route's ``scenarios``, so
suites list them as data) and a class that plays it. The leaderboard-1.0 classes are named as in
scenario_runner and defined by LB1.0's ``ScenarioN`` ids (``{"name": "Scenario3", "at": 215.0,
"trigger": [x, y]}``); the harder classes kept for leaderboard-2.0-style suites are named by
their class (``{"name": "ParkedObstacle", "at": 39.0}``).

Life cycle, as scenario_runner's ``RouteScenario`` runs them:

1. **Built** with the route (:meth:`Scenario.__init__`): its geometry is worked out on the
   town; one that cannot be built raises :class:`ScenarioSetupError` (LB1.0 skips it:
   "Skipping scenario ... due to setup error"), so the placement drops it.
2. **Set up** at reset (:meth:`Scenario.setup`): props that are there from the start
   (ControlLoss's debris).
3. **Triggered** when the ego's progress along the route reaches its trigger (LB1.0's
   ``ScenarioTriggerer``: the ego's route point within 1.5 m of the trigger location), once:
   :meth:`Scenario.start`. Scenarios trigger on the ego's position, never on time.
4. **Updated** every step after that (:meth:`Scenario.update`) until it ends (``done``).
5. **Timed out** (leaderboard 2.0's ``ScenarioTimeout``, only classes with a :attr:`Scenario.timeout`):
   a scenario that blocks the route gives the ego that many seconds from its trigger to get
   past; then it ends, its actors are removed and a ``scenario_timeouts`` event is reported
   (:meth:`Scenario.time_out`). While such a scenario runs, the agent-blocked criterion is off
   (LB2.0's ``AC_SwitchActorBlockedTest``): waiting behind a blocked lane is not being blocked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from pcsg_bench.core.events import make_event
from pcsg_bench.envs.actors.contacts import Footprint
from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.signals import GREEN, RED
from pcsg_bench.envs.road.town import Town
from pcsg_bench.envs.scenarios.geometry import LanePoint, lane_point, route_pose

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = [
    "TRIGGER_DISTANCE",
    "RouteProgress",
    "Scenario",
    "ScenarioSetupError",
]

# leaderboard route_scenario.py ``scenario_trigger_distance``: a scenario starts when the ego's
# route point comes within this of its trigger location [m].
TRIGGER_DISTANCE = 1.5
# The ego's progress is searched among the dense route points this far behind / ahead of the last.
PROGRESS_BACK = 3
PROGRESS_AHEAD = 40
CLEAR_HALF_WIDTH = 1.75  # [m] background vehicles this close to the route are cleared off it


class ScenarioSetupError(ValueError):
    """A scenario that cannot be built where its definition puts it (no room, no junction
    ahead, no lane): LB1.0 skips such a scenario, and so does the placement."""


class RouteProgress:
    """The ego's nearest dense route point, tracked forwards (as LB1.0's ``ScenarioTriggerer``).

    Args:
        route: The route.
    """

    def __init__(self, route: Route) -> None:
        self.route = route
        self.index = 0

    def update(self, world: World) -> int:
        """Advance to the ego's nearest dense point; returns its index."""
        ego = world.ego
        dense = self.route.dense
        lo = max(0, self.index - PROGRESS_BACK)
        hi = min(len(dense), self.index + PROGRESS_AHEAD)
        d2 = (dense[lo:hi, 0] - ego.position[0]) ** 2 + (dense[lo:hi, 1] - ego.position[1]) ** 2
        self.index = max(self.index, lo + int(np.argmin(d2)))
        return self.index

    @property
    def s(self) -> float:
        """Route metres of the ego's route point [m]."""
        return float(self.route.dense_s[self.index])


class Scenario:
    """A scenario on a route: subclasses define :attr:`name` and override the hooks.

    Args:
        spec: The definition (``name``, ``at``, optional ``trigger`` and class fields).
        route: The route it is attached to.
        town: The route's town.
        others: Footprints of the props earlier scenarios of the route spawn (it cannot
            spawn into them).

    Attributes:
        spec: The definition.
        route: The route.
        town: The town.
        world: The world it plays in (set by :meth:`setup`).
        triggered: Whether it has been triggered.
        triggered_at: Simulated time of the trigger [s].
        done: Whether it has ended.
        actors: Actors it created (props, walkers, cyclists, vehicles), alive or not.

    Raises:
        ValueError: A bad definition.
        ScenarioSetupError: It cannot be built on this route.
    """

    #: The scenario_runner class name (also the definition's ``name`` for non-LB1.0 classes).
    name: ClassVar[str] = ""
    #: LB1.0 ``ScenarioN`` ids played by this class (empty for the LB2.0-style classes).
    ids: ClassVar[tuple[str, ...]] = ()
    #: Definition fields besides ``name`` (the required ones first).
    fields: ClassVar[tuple[str, ...]] = ("at", "trigger")
    required: ClassVar[tuple[str, ...]] = ("at",)
    #: LB2.0's ``_scenario_timeout`` [s] from the trigger for the classes that block the route;
    #: None: the scenario never times out (every LB1.0 class).
    timeout: ClassVar[float | None] = None

    def __init__(
        self, spec: dict, route: Route, town: Town, others: Sequence[Footprint] = ()
    ) -> None:
        self.spec = dict(spec)
        self.route = route
        self.town = town
        self.others = list(others)
        self.world: World | None = None
        self.triggered = False
        self.triggered_at: float | None = None
        self.done = False
        self.actors: list = []
        self._check_fields()
        self.plan()

    # ------------------------------------------------------------------ definition
    def _check_fields(self) -> None:
        spec = self.spec
        unknown = sorted(set(spec) - {"name", *self.fields})
        if unknown:
            raise ValueError(
                f"{spec['name']}: unknown fields {unknown}; valid: {list(self.fields)}"
            )
        for key in self.required:
            if key not in spec:
                raise ValueError(f"{spec['name']} needs {key!r}")
        if "at" in self.fields:
            at = spec.get("at")
            if not _is_number(at) or not 0.0 <= at <= self.route.length:
                raise ValueError(
                    f"{spec['name']} needs 'at' (route metres in [0, {self.route.length:.0f}]), "
                    f"got {at!r}"
                )
        trigger = spec.get("trigger")
        if trigger is not None:
            if not (
                isinstance(trigger, (list, tuple))
                and len(trigger) == 2
                and all(_is_number(v) for v in trigger)
            ):
                raise ValueError(f"{spec['name']}: 'trigger' must be [x, y], got {trigger!r}")
            x, y, _h, _i = route_pose(self.route, float(spec["at"]))
            if math.hypot(trigger[0] - x, trigger[1] - y) >= TRIGGER_DISTANCE:
                raise ValueError(
                    f"{spec['name']}: its trigger {list(trigger)} is not within "
                    f"{TRIGGER_DISTANCE} m of the route point at {spec['at']} m (it could never fire)"
                )

    @property
    def at(self) -> float:
        """Route metres where it triggers [m]."""
        return float(self.spec["at"])

    @property
    def trigger_location(self) -> tuple[float, float]:
        """Its trigger location (the route point at ``at`` unless the definition gives one)."""
        trigger = self.spec.get("trigger")
        if trigger is not None:
            return float(trigger[0]), float(trigger[1])
        x, y, _h, _i = route_pose(self.route, self.at)
        return x, y

    def reference(self) -> LanePoint:
        """The lane point of the trigger location (scenario_runner's ``_reference_waypoint``)."""
        x, y = self.trigger_location
        return lane_point(self.town, self.route, x, y, self.at)

    @classmethod
    def subtype_at(cls, route: Route, at: float, name: str) -> str:
        """The route-dependent variant of scenario ``name`` triggered at ``at`` route metres
        (LB1.0's ``get_scenario_type``): ``valid`` if the class has none, ``none`` where the
        route rules it out."""
        return "valid"

    def subtype(self) -> str:
        """This scenario's variant (:meth:`subtype_at` of its trigger)."""
        return self.subtype_at(self.route, self.at, self.spec["name"])

    def next_junction(self) -> int:
        """Route-order index of the first junction after the trigger (``route.junctions``,
        ``route.junction_spans()``), where LB2.0's junction scenarios play.

        Raises:
            ScenarioSetupError: No junction after the trigger.
        """
        _x, _y, _h, i0 = route_pose(self.route, self.at)
        for k, (first, _last) in enumerate(self.route.junction_spans()):
            if first > i0:
                return k
        raise ScenarioSetupError(f"{self.name} at {self.at} m: no junction ahead")

    def footprints(self) -> list[Footprint]:
        """Props it leaves standing from reset on, for the spawn checks of the scenarios built
        after it (a later scenario cannot spawn into them)."""
        return []

    def describe(self) -> dict:
        """What ``routes list --json`` shows of it: the definition, its class and subtype."""
        return {**self.spec, "class": self.name, "subtype": self.subtype()}

    # ------------------------------------------------------------------- life cycle
    def plan(self) -> None:
        """Work out the geometry on the town (raise :class:`ScenarioSetupError` if impossible)."""

    def setup(self, world: World) -> None:
        """At reset: place what is there from the start."""
        self.world = world

    def reached(self, progress: RouteProgress) -> bool:
        """Whether the ego's progress has reached the trigger."""
        return progress.s >= self.at

    def start(self, progress: RouteProgress) -> None:
        """The trigger: set the scenario going."""

    def update(self, progress: RouteProgress) -> None:
        """One step after the trigger (set ``done`` when it ends)."""
        self.done = True

    @property
    def running_timeout(self) -> bool:
        """Whether its timeout is running (triggered, not ended, a class with a timeout)."""
        return self.timeout is not None and self.triggered and not self.done

    def timed_out(self) -> bool:
        """Whether its timeout has run out."""
        assert self.world is not None and self.triggered_at is not None
        return self.running_timeout and self.world.time - self.triggered_at > self.timeout

    def time_out(self) -> dict:
        """End it by its timeout: remove its actors; returns the ``scenario_timeouts`` event."""
        world = self.world
        assert world is not None
        self.remove_actors()
        self.done = True
        x, y = float(world.ego.position[0]), float(world.ego.position[1])
        return make_event("scenario_timeouts", world.time, (x, y)).to_json()

    def ego_arriving(self, point: tuple[float, float], seconds: float, distance: float) -> bool:
        """Whether the ego is less than ``seconds`` (at its speed) or ``distance`` from a point:
        scenario_runner's ``InTimeToArrivalToLocation`` or ``InTriggerDistanceToLocation``."""
        ego = self.world.ego
        d = math.hypot(ego.position[0] - point[0], ego.position[1] - point[1])
        return d < distance or (ego.speed > 0 and d / ego.speed < seconds)

    def freeze_lights(self, junction: int, green: tuple[str, ...]) -> None:
        """Hold a junction's lights green on the arms ``green``, red on every other
        (scenario_runner's ``TrafficLightFreezer``), until ``signals.release``."""
        world = self.world
        arms = self.town.junctions[junction].arms
        states = {arm: GREEN if arm in green else RED for arm in arms}
        world.signals.override(junction, states, world.time)

    def clear_route(self, s_from: float, s_to: float, lanes: frozenset[int] = frozenset()) -> None:
        """Remove the background vehicles on the route between two route metres (within
        :data:`CLEAR_HALF_WIDTH` of it) and on ``lanes``: LB2.0's background clearing the ego's
        way (``LeaveSpaceInFront``, ``RemoveRoadLane``, ``HandleJunctionScenario``)."""
        world, route = self.world, self.route
        assert world is not None
        i_lo, i_hi = np.searchsorted(route.dense_s, [s_from, s_to])
        seg = route.dense[i_lo : i_hi + 1]
        for v in list(world.traffic.vehicles):
            if v in self.actors:
                continue
            near = len(seg) > 0 and float(np.hypot(*(seg - v.position).T).min()) < CLEAR_HALF_WIDTH
            if near or v.lane_uid in lanes:
                world.traffic.remove_vehicle(v)

    def remove_actors(self) -> None:
        """Remove the actors it created that are still in the world (LB2.0's ``ActorDestroy``)."""
        world = self.world
        assert world is not None
        for actor in self.actors:
            if actor in world.obstacles:
                world.remove_obstacle(actor)
            elif actor in world.traffic.vehicles:
                world.traffic.remove_vehicle(actor)
            elif actor in world.pedestrians.peds:
                world.pedestrians.remove(actor)
            elif actor in world.flat_props:
                world.flat_props.remove(actor)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
