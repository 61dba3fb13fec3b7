"""Leaderboard 2.0's minimum-speed criterion (scenario_runner's ``MinimumSpeedRouteTest``).

LB2.0 penalises an ego that drives much slower than the traffic around it. The route is cut into
``checkpoints`` segments of equal length (LB2.0's ``route_scenario.py``: 4). While the ego drives
a segment, every step with background vehicles around it adds the ego's speed and the mean speed
of those vehicles; once its route progress is more than one segment length past the last
checkpoint, the segment is scored ``100 × mean ego speed / (ratio × mean traffic speed)``,
rounded to 2 decimals (100 when no step had traffic), and a value below 100 is a min-speed
infraction (its penalty is LB2.0's, :mod:`pcsg_bench.leaderboard.metrics_lb2`). When the route
ends, the segment in progress is scored too if the ego has passed 95 % of the route (LB2.0:
"routes end at around 99 %"); otherwise it is dropped, as LB2.0 drops it.

*Surrounding* traffic: LB2.0 averages the vehicles of its ``BackgroundActivity``, which keeps
cars only near the ego — within its road behaviour's max radius, (2 front vehicles + 1) × 15 m
spawn distance = 45 m plus 1.7 m per m/s of the ego's speed (``background_activity.py``,
``_get_road_radius`` and ``_radius_increase_ratio``). pcsg-bench's background fills the town, so
the mean is over the background cars within that radius of the ego; scenario actors and cyclists
are left out, as LB2.0's ``role_name == 'background'`` cars are only the background's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.core.events import make_event
from pcsg_bench.envs.actors.base import ActorKind
from pcsg_bench.envs.road.routes import Route

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["MinSpeedConfig", "MinSpeedTest"]


@dataclass(frozen=True)
class MinSpeedConfig:
    """LB2.0's minimum-speed constants (defaults are LB2.0's).

    Attributes:
        checkpoints: Route segments of equal length, each scored once [-].
        ratio: The ego is measured against this fraction of the traffic's mean speed [-].
        final_fraction: At the route's end the segment in progress is scored only if the ego
            has passed this fraction of the route [-].
        radius: Background cars this close to the ego count as its surrounding traffic [m].
        radius_per_speed: ... plus this much per m/s of the ego's speed [m/(m/s)].
    """

    checkpoints: int = 4
    ratio: float = 1.0
    final_fraction: float = 0.95
    radius: float = 45.0
    radius_per_speed: float = 1.7

    def __post_init__(self) -> None:
        if self.checkpoints < 1:
            raise ValueError("MinSpeedConfig.checkpoints must be >= 1")
        if not (self.ratio > 0 and self.radius > 0 and self.radius_per_speed >= 0):
            raise ValueError("MinSpeedConfig.ratio and radius must be > 0, radius_per_speed >= 0")
        if not 0.0 < self.final_fraction <= 1.0:
            raise ValueError("MinSpeedConfig.final_fraction must be in (0, 1]")


class MinSpeedTest:
    """The min-speed criterion of one route, updated once per env step after route completion.

    Args:
        route: The route being driven.
        world: Its world (the ego, the background and the scenarios' actors).
        config: The constants.

    Attributes:
        values: Each scored segment's percentage, in route order [%].
    """

    def __init__(self, route: Route, world: World, config: MinSpeedConfig | None = None) -> None:
        self.world = world
        self.config = config or MinSpeedConfig()
        self.length = float(route.dense_s[-1])
        self.segment = self.length / self.config.checkpoints
        self.values: list[float] = []
        self._last_checkpoint = 0.0  # route metres where the current segment began
        self._ego_sum = 0.0
        self._traffic_sum = 0.0
        self._points = 0

    def update(self, progress_m: float) -> list[dict]:
        """One step, the ego's route progress being ``progress_m``; returns its event, if any."""
        out = []
        # LB2.0 closes a segment before it adds the step's speeds to the next one.
        if progress_m - self._last_checkpoint > self.segment:
            out += self._score_segment()
            self._last_checkpoint = progress_m
        traffic = self._traffic_speeds()
        if traffic.size:
            self._ego_sum += self.world.ego.speed
            self._traffic_sum += float(traffic.mean())
            self._points += 1
        return out

    def finish(self, progress_m: float) -> list[dict]:
        """At the route's end: score the segment in progress if the ego is near the goal."""
        if progress_m / self.length > self.config.final_fraction:
            return self._score_segment()
        return []

    def _score_segment(self) -> list[dict]:
        if self._points > 0 and self._traffic_sum > 0.0:
            ego, traffic = self._ego_sum / self._points, self._traffic_sum / self._points
            value = round(ego / (self.config.ratio * traffic) * 100.0, 2)
        else:
            value = 100.0
        self.values.append(value)
        self._ego_sum = self._traffic_sum = 0.0
        self._points = 0
        if value >= 100.0:
            return []
        ego = self.world.ego
        position = (float(ego.position[0]), float(ego.position[1]))
        event = make_event("min_speed_infractions", self.world.time, position, percentage=value)
        return [event.to_json()]

    def _traffic_speeds(self) -> np.ndarray:
        """Speeds of the background cars around the ego [m/s]."""
        world = self.world
        ego = world.ego
        scripted = set()
        if world.scenarios is not None:
            scripted = {id(a) for sc in world.scenarios.scenarios for a in sc.actors}
        cars = [
            v for v in world.traffic.vehicles if v.kind == ActorKind.CAR and id(v) not in scripted
        ]
        if not cars:
            return np.zeros(0)
        xy = np.array([v.position for v in cars], dtype=float)
        radius = self.config.radius + self.config.radius_per_speed * ego.speed
        d = np.hypot(xy[:, 0] - ego.position[0], xy[:, 1] - ego.position[1])
        near = d <= radius
        return np.array([cars[i].speed for i in np.flatnonzero(near)], dtype=float)
