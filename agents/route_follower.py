"""A privileged route follower that ignores every traffic rule (tests, benchmarks).

Pure pursuit on the dense route at a constant target speed with a proportional speed
controller. It neither yields nor stops: scripted tests use it to run red lights, roll through
stop signs or drive into obstacles, and the speed benchmark uses it as a cheap driver.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent

__all__ = ["RouteFollower"]


class RouteFollower(Agent):
    """Follow the route's dense path at ``target_speed``, ignoring traffic and rules.

    Args:
        target_speed: Cruise speed [m/s].
        lookahead: Pure-pursuit look-ahead distance [m].
        stop_at: Optional route distance [m] at which to stop and stay stopped.
    """

    name = "route_follower"
    privileged = True

    def __init__(
        self, target_speed: float = 6.0, lookahead: float = 5.0, stop_at: float | None = None
    ) -> None:
        if target_speed < 0 or lookahead <= 0:
            raise ValueError("RouteFollower needs target_speed >= 0 and lookahead > 0")
        self.target_speed = float(target_speed)
        self.lookahead = float(lookahead)
        self.stop_at = stop_at
        self._env = None
        self._index = 0

    def bind(self, env: Any) -> None:
        self._env = env
        self._index = 0

    def act(self, obs: dict) -> np.ndarray:
        env = self._env
        if env is None:
            raise RuntimeError("RouteFollower.act() before bind(): it is a privileged agent")
        route, ego = env.route, env.world.ego
        x, y = float(ego.position[0]), float(ego.position[1])
        lo = max(0, self._index - 5)
        hi = min(len(route.dense), self._index + 40)
        d = np.hypot(route.dense[lo:hi, 0] - x, route.dense[lo:hi, 1] - y)
        self._index = lo + int(np.argmin(d))
        ahead = min(self._index + int(self.lookahead), len(route.dense) - 1)
        tx, ty = route.dense[ahead]
        rx, ry = ego.rear_axle
        alpha = math.atan2(ty - ry, tx - rx) - ego.heading
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        dist = max(math.hypot(tx - rx, ty - ry), 1.0)
        wheel = math.atan2(2.0 * ego.spec.wheelbase * math.sin(alpha), dist)
        steer = float(np.clip(-wheel / math.radians(ego.spec.max_wheel_angle_deg), -1.0, 1.0))
        target = self.target_speed
        if self.stop_at is not None and route.dense_s[self._index] >= self.stop_at:
            target = 0.0
        err = target - ego.speed
        throttle = float(np.clip(0.6 * err, 0.0, 1.0))
        brake = float(np.clip(-0.5 * err, 0.0, 1.0)) if err < -0.2 or target == 0.0 else 0.0
        if target == 0.0:
            throttle, brake = 0.0, 1.0
        return np.array([steer, throttle, brake], dtype=np.float32)
