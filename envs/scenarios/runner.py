"""The scenarios of a route in a world: built at reset, triggered by the ego's progress."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.scenarios.base import RouteProgress, Scenario
from pcsg_bench.envs.scenarios.registry import build_scenario

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["ScenarioRunner", "attach_scenarios"]


class ScenarioRunner:
    """Builds a route's scenarios in a world and plays them (called by :meth:`World.step`).

    Scenarios are built in their definitions' order, each seeing the props of those before it.

    Args:
        world: The world the scenarios play in.
        route: The route whose scenarios they are.

    Raises:
        ValueError: A definition that is bad or cannot be built on the route.
    """

    def __init__(self, world: World, route: Route) -> None:
        self.world = world
        self.route = route
        self.progress = RouteProgress(route)
        self.scenarios: list[Scenario] = []
        self.events: list[dict] = []  # scenario timeouts since the criteria last took them
        placed = []
        for spec in route.scenarios:
            sc = build_scenario(spec, route, world.town, placed)
            placed += sc.footprints()
            self.scenarios.append(sc)
        for sc in self.scenarios:
            sc.setup(world)

    def update(self) -> None:
        """One step: trigger the scenarios the ego has reached, update the running ones."""
        progress = self.progress
        progress.update(self.world)
        for sc in self.scenarios:
            if sc.done:
                continue
            if not sc.triggered:
                if not sc.reached(progress):
                    continue
                sc.triggered = True
                sc.triggered_at = self.world.time
                sc.start(progress)
            sc.update(progress)
            if sc.timed_out():
                self.events.append(sc.time_out())

    @property
    def blocked_test_suspended(self) -> bool:
        """Whether a scenario's timeout is running (LB2.0 switches the agent-blocked test off)."""
        return any(sc.running_timeout for sc in self.scenarios)

    def take_events(self) -> list[dict]:
        """The scenario-timeout events since the last call (the criteria report them)."""
        events, self.events = self.events, []
        return events


def attach_scenarios(world: World, route: Route) -> ScenarioRunner:
    """Build a route's scenarios in a world and register them for per-step updates."""
    runner = ScenarioRunner(world, route)
    world.scenarios = runner
    return runner
