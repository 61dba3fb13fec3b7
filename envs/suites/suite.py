"""A route suite: a named, ordered collection of route specs, with the background they run in."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pcsg_bench.envs.road.routes import RouteSpec

__all__ = ["LB1_BACKGROUND", "LB1_VEHICLE_DENSITY", "LEADERBOARDS", "Background", "RouteSuite"]

#: The leaderboards whose rules a suite's routes can run by (:attr:`RouteSuite.leaderboard`).
LEADERBOARDS = ("1.0", "2.0")

#: LB1.0's background traffic, as a density: ``route_scenario.py`` spawns 120 vehicles in Town05
#: (``town_amount``), whose driving lanes outside junctions measure 17.36 km (its OpenDRIVE map as
#: converted to SUMO's ``Town05.net.xml``, parking lanes excluded): 120 / 17.36 km = 6.91 vehicles
#: per km of road lane, the density our traffic keeps around the ego [1/km].
LB1_VEHICLE_DENSITY = round(120 / 17.36, 2)


@dataclass(frozen=True)
class Background:
    """The background activity of a suite's routes (``None``: the world's default).

    Attributes:
        vehicle_density: Background vehicles per km of road lane around the ego [1/km].
        pedestrian_density: Pedestrians per km of sidewalk around the ego [1/km].
    """

    vehicle_density: float | None = None
    pedestrian_density: float | None = None

    def __post_init__(self) -> None:
        for name in ("vehicle_density", "pedestrian_density"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
            ):
                raise ValueError(f"Background.{name} must be a finite number >= 0, got {value!r}")

    def to_dict(self) -> dict:
        """JSON form (:meth:`from_dict` gives it back)."""
        return {
            "vehicle_density": self.vehicle_density,
            "pedestrian_density": self.pedestrian_density,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Background:
        """The background of a :meth:`to_dict` dict.

        Raises:
            ValueError: Not a dict, an unknown key or a bad value.
        """
        if not isinstance(data, dict):
            raise ValueError(f"a background must be a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - {"vehicle_density", "pedestrian_density"})
        if unknown:
            raise ValueError(f"unknown background keys {unknown}")
        return cls(**data)


#: LB1.0's background: 120 vehicles in Town05 as a density, no pedestrians (its only walkers are
#: ``DynamicObjectCrossing``'s).
LB1_BACKGROUND = Background(vehicle_density=LB1_VEHICLE_DENSITY, pedestrian_density=0.0)


@dataclass(frozen=True)
class RouteSuite:
    """An ordered set of routes.

    Attributes:
        name: Suite name.
        description: One line for ``pcsg-bench routes list``.
        routes: The route specs, in order.
        with_scenarios: Place LB1.0's scenarios on each route without scenarios of its own
            when the route is built (:func:`~pcsg_bench.envs.scenarios.placement.lb1_scenarios`,
            as TransFuser's Town05 evaluation placed them): the evaluation suites and
            ``training-scenarios`` get theirs this way, so a suite of seeded random routes gets
            them without building every route first.
        background: The background traffic and pedestrians its routes run in (the env's
            ``vehicle_density`` / ``pedestrian_density`` arguments win over it).
        leaderboard: Whose rules its routes run by: ``"1.0"`` (TransFuser's Town05 routes) or
            ``"2.0"`` (leaderboard 2.0's route timeout, ``CriteriaConfig.rules = "lb2"``; the
            suite's rules win over the env's ``criteria``).
    """

    name: str
    description: str
    routes: tuple[RouteSpec, ...]
    with_scenarios: bool = False
    background: Background = field(default_factory=Background)
    leaderboard: str = "1.0"

    def __post_init__(self) -> None:
        if self.leaderboard not in LEADERBOARDS:
            raise ValueError(
                f"route suite {self.name!r}: leaderboard must be one of {LEADERBOARDS}, "
                f"got {self.leaderboard!r}"
            )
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
