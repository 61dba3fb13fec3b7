"""A route suite: a named, ordered collection of route specs."""

from __future__ import annotations

from dataclasses import dataclass

from pcsg_bench.envs.road.routes import RouteSpec

__all__ = ["RouteSuite"]


@dataclass(frozen=True)
class RouteSuite:
    """An ordered set of routes.

    Attributes:
        name: Suite name.
        description: One line for ``pcsg-bench routes list``.
        routes: The route specs, in order.
        with_scenarios: Attach scenarios to each route without its own when the route is built,
            as the generated suites and ``town05-long-like`` place them
            (:func:`~pcsg_bench.envs.suites.generation.scenarios_for`): the way a suite of
            seeded random routes gets CARLA-style scenarios without building every route first.
    """

    name: str
    description: str
    routes: tuple[RouteSpec, ...]
    with_scenarios: bool = False

    def __post_init__(self) -> None:
        if not self.routes:
            raise ValueError(f"route suite {self.name!r} has no routes")
        ids = [r.route_id for r in self.routes]
        if len(set(ids)) != len(ids):
            raise ValueError(f"route suite {self.name!r} has duplicate route ids")

    def __len__(self) -> int:
        return len(self.routes)

    @property
    def route_ids(self) -> list[str]:
        """Route ids in order."""
        return [r.route_id for r in self.routes]

    @property
    def towns(self) -> list[str]:
        """Towns used, in order of first appearance."""
        return list(dict.fromkeys(r.town for r in self.routes))

    def spec(self, route: int | str) -> RouteSpec:
        """A route spec by index or id.

        Raises:
            ValueError: Unknown id or index out of range (the message lists the valid ones).
        """
        if isinstance(route, (int,)) and not isinstance(route, bool):
            if not 0 <= route < len(self.routes):
                raise ValueError(
                    f"route index {route} out of range for suite {self.name!r} (0..{len(self.routes) - 1})"
                )
            return self.routes[route]
        for r in self.routes:
            if r.route_id == route:
                return r
        shown = self.route_ids[:10]
        more = f" ... ({len(self.routes)} routes)" if len(self.routes) > 10 else ""
        raise ValueError(
            f"unknown route {route!r} in suite {self.name!r}; valid ids: {shown}{more}"
        )
