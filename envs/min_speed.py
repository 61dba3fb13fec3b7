"""The ego's speed against the surrounding traffic's, per route segment: leaderboard 2.0's
minimum-speed criterion and Bench2Drive's efficiency (scenario_runner's ``MinimumSpeedRouteTest``).

The route is cut into segments of equal length: 4 for LB2.0's criterion (``route_scenario.py``:
``checkpoints=4``), 20 for Bench2Drive's efficiency (its fork: ``checkpoints=20``). While the ego
drives a segment, every step with background vehicles around it adds the ego's speed and the
mean speed of those vehicles; once its route progress is more than one segment length past the
last checkpoint, the segment is scored ``100 × mean ego speed / (ratio × mean traffic speed)``,
rounded to 2 decimals (100 when no step had traffic). When the route ends, the segment in
progress is scored too if the ego has passed 95 % of the route ("routes end at around 99 %");
otherwise it is dropped, as LB2.0 drops it. An LB2.0 segment below 100 is a min-speed infraction
(its penalty: :mod:`pcsg_bench.leaderboard.metrics_lb2`); Bench2Drive's efficiency is the mean
of its 20 values.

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

from pcsg_bench.envs.actors.base import ActorKind

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["MinSpeedConfig", "MinSpeedTest", "surrounding_traffic_speed"]


@dataclass(frozen=True)
class MinSpeedConfig:
    """The minimum-speed constants (defaults are LB2.0's and Bench2Drive's).

    Attributes:
        checkpoints: LB2.0's route segments of equal length, each scored once [-].
        efficiency_checkpoints: Bench2Drive's segments for its efficiency [-].
        ratio: The ego is measured against this fraction of the traffic's mean speed [-].
        final_fraction: At the route's end the segment in progress is scored only if the ego
            has passed this fraction of the route [-].
        radius: Background cars this close to the ego count as its surrounding traffic [m].
        radius_per_speed: ... plus this much per m/s of the ego's speed [m/(m/s)].
    """

    checkpoints: int = 4
    efficiency_checkpoints: int = 20
    ratio: float = 1.0
    final_fraction: float = 0.95
    radius: float = 45.0
    radius_per_speed: float = 1.7

    def __post_init__(self) -> None:
        if self.checkpoints < 1 or self.efficiency_checkpoints < 1:
            raise ValueError("MinSpeedConfig.checkpoints and efficiency_checkpoints must be >= 1")
        if not (self.ratio > 0 and self.radius > 0 and self.radius_per_speed >= 0):
            raise ValueError("MinSpeedConfig.ratio and radius must be > 0, radius_per_speed >= 0")
        if not 0.0 < self.final_fraction <= 1.0:
            raise ValueError("MinSpeedConfig.final_fraction must be in (0, 1]")


def surrounding_traffic_speed(world: World, config: MinSpeedConfig) -> float | None:
    """Mean speed of the background cars around the ego [m/s]; None when there are none."""
    ego = world.ego
    scripted = set()
    if world.scenarios is not None:
        scripted = {id(a) for sc in world.scenarios.scenarios for a in sc.actors}
    cars = [v for v in world.traffic.vehicles if v.kind == ActorKind.CAR and id(v) not in scripted]
    if not cars:
        return None
    xy = np.array([v.position for v in cars], dtype=float)
    radius = config.radius + config.radius_per_speed * ego.speed
    near = np.hypot(xy[:, 0] - ego.position[0], xy[:, 1] - ego.position[1]) <= radius
    if not near.any():
        return None
    return float(np.mean([cars[i].speed for i in np.flatnonzero(near)]))


class MinSpeedTest:
    """One segmentation of a route, updated once per env step after route completion.

    Args:
        length: The route's length [m].
        checkpoints: Its number of segments.
        config: The constants.

    Attributes:
        values: Each scored segment's percentage, in route order [%].
    """

    def __init__(self, length: float, checkpoints: int, config: MinSpeedConfig) -> None:
        self.config = config
        self.length = float(length)
        self.segment = self.length / checkpoints
        self.values: list[float] = []
        self._last_checkpoint = 0.0  # route metres where the current segment began
        self._ego_sum = 0.0
        self._traffic_sum = 0.0
        self._points = 0

    def update(
        self, progress_m: float, ego_speed: float, traffic_speed: float | None
    ) -> list[float]:
        """One step at route progress ``progress_m``; returns the segment value it scored, if any."""
        out = []
        # LB2.0 closes a segment before it adds the step's speeds to the next one.
        if progress_m - self._last_checkpoint > self.segment:
            out.append(self._score_segment())
            self._last_checkpoint = progress_m
        if traffic_speed is not None:
            self._ego_sum += ego_speed
            self._traffic_sum += traffic_speed
            self._points += 1
        return out

    def finish(self, progress_m: float) -> list[float]:
        """At the route's end: score the segment in progress if the ego is near the goal."""
        if progress_m / self.length > self.config.final_fraction:
            return [self._score_segment()]
        return []

    def _score_segment(self) -> float:
        if self._points > 0 and self._traffic_sum > 0.0:
            ego, traffic = self._ego_sum / self._points, self._traffic_sum / self._points
            value = round(ego / (self.config.ratio * traffic) * 100.0, 2)
        else:
            value = 100.0
        self.values.append(value)
        self._ego_sum = self._traffic_sum = 0.0
        self._points = 0
        return value
