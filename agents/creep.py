"""Creeping: a learned driver that has stood still for long with nothing ahead drives on slowly.

Imitation-learned drivers that read their own speed learn "standing → keep standing" from expert
data, where a standing ego mostly stands for the next seconds (the *inertia problem*, Codevilla
et al., ICCV 2019). TransFuser++ (Jaeger et al., ICCV 2023) answers it at the agent level: after
standing still for a long time it creeps forward for a moment, unless its LiDAR sees something
right ahead. :class:`CreepRule` is that rule, reimplemented on this benchmark's ``lidar_bev``:

1. Count the steps the ego has stood (speed below ``standing_speed``).
2. Once it has stood for ``standing_s`` (longer than the longest red phase of the towns, so a
   correctly waiting car is not pushed through a red light), creep for ``duration_s``: the
   controller's desired speed is raised to at least ``speed``.
3. While creeping it steers along the network's path, straight ahead when that path is too
   short to give a direction (:meth:`CreepRule.path`).
4. Only while the *clear box* is empty: the ``lidar_bev`` cells above the height split (channel 1:
   vehicles, pedestrians, obstacles, never the ground) within ``clear_length`` ahead of the rear
   axle and ``clear_half_width`` either side. A car standing against an obstacle does not creep
   into it.

It reads only the observation (``measurements[0]`` and ``lidar_bev``), so a non-privileged agent
may use it. Off by default; ``pcsg-bench evaluate --creep`` switches it on for the checkpoint
agents of :data:`CREEP_AGENTS` (``docs/agents.md`` §Creeping).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["CREEP_AGENTS", "CreepConfig", "CreepRule"]

#: Registered agents that accept ``creep=CreepConfig(...)``: the waypoint networks driven by
#: ``CheckpointAgent`` (InterFuser has its own safety controller, which caps the speed instead).
CREEP_AGENTS = ("pcsg", "late_fusion", "transfuser", "geometric_fusion", "transfuser_plus")


@dataclass(frozen=True)
class CreepConfig:
    """When and how a standing agent creeps.

    Attributes:
        standing_s: Standing time after which it creeps [s]. Above the longest red phase of the
            towns (2 phases of ≤ 30 s green + 3 s yellow + 2 s all-red each: ≤ 37 s of red).
        standing_speed: Below this speed the ego counts as standing [m/s].
        duration_s: How long one creep lasts [s]; the standing count restarts after it.
        speed: Desired-speed floor while creeping [m/s].
        clear_length: Length of the clear box ahead of the rear axle [m] (the ego's front is
            ≈ 3.6 m ahead of it).
        clear_half_width: Half-width of the clear box [m] (the ego's half-width 1.05 m plus a
            margin).
        step_s: Period of the env steps the agent is called at [s] (the world's 0.1 s).
        min_path: While creeping, a predicted path whose last waypoint lies nearer than this is
            replaced by a straight one [m]: a standing network's waypoints bunch up near the
            origin, and the steering angle to such an aim point is noise.
    """

    standing_s: float = 45.0
    standing_speed: float = 0.1
    duration_s: float = 2.0
    speed: float = 2.0
    clear_length: float = 8.0
    clear_half_width: float = 1.5
    step_s: float = 0.1
    min_path: float = 1.0

    def __post_init__(self) -> None:
        for key, value in asdict(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"CreepConfig.{key} must be finite and > 0, got {value!r}")

    def steps(self, seconds: float) -> int:
        """``seconds`` in env steps (at least 1)."""
        return max(1, round(seconds / self.step_s))


class CreepRule:
    """The creeping state of one route (see the module docstring).

    Args:
        config: Thresholds and geometry (defaults: :class:`CreepConfig`).
        px_per_m: ``lidar_bev`` resolution [cells per metre] (the sensor preset's
            ``bev_px_per_m``: 4 for ``small``, 8 for ``paper``).

    Attributes:
        standing_steps: Steps stood since the last move or creep.
        creep_steps_left: Steps of the current creep still to drive (0 when not creeping).
        creeps: Creeps started on this route.
    """

    def __init__(self, config: CreepConfig | None = None, px_per_m: float = 4.0) -> None:
        if not (math.isfinite(px_per_m) and px_per_m > 0):
            raise ValueError(f"px_per_m must be finite and > 0, got {px_per_m!r}")
        self.config = config or CreepConfig()
        self.px_per_m = float(px_per_m)
        self.reset()

    def reset(self) -> None:
        """Start a route: nothing stood, no creep."""
        self.standing_steps = 0
        self.creep_steps_left = 0
        self.creeps = 0

    def clear_ahead(self, lidar_bev: np.ndarray) -> bool:
        """Whether the clear box holds no LiDAR point above the height split.

        Args:
            lidar_bev: ``(2, Hb, Wb)`` pseudo-image (row 0 farthest ahead, column 0 farthest left,
                the ego's rear axle at the bottom edge's centre).
        """
        bev = np.asarray(lidar_bev)
        if bev.ndim != 3 or bev.shape[0] != 2:
            raise ValueError(f"lidar_bev must have shape (2, Hb, Wb), got {bev.shape}")
        c = self.config
        rows, cols = bev.shape[1:]
        depth = min(rows, math.ceil(c.clear_length * self.px_per_m))
        half = math.ceil(c.clear_half_width * self.px_per_m)
        mid = cols // 2
        box = bev[1, rows - depth :, max(0, mid - half) : mid + half]
        return not bool(np.any(box > 0))

    def step(self, speed: float, lidar_bev: np.ndarray) -> float | None:
        """Advance one env step.

        Args:
            speed: The ego's speed [m/s] (``measurements[0]``).
            lidar_bev: This step's ``lidar_bev``.

        Returns:
            The desired-speed floor [m/s] while creeping, else None (drive the network's speed).
        """
        c = self.config
        if self.creep_steps_left > 0:
            if not self.clear_ahead(lidar_bev):
                self.creep_steps_left = 0  # something appeared ahead: stop creeping, wait again
                return None
            self.creep_steps_left -= 1
            return c.speed
        self.standing_steps = self.standing_steps + 1 if speed < c.standing_speed else 0
        if self.standing_steps >= c.steps(c.standing_s) and self.clear_ahead(lidar_bev):
            self.standing_steps = 0
            self.creep_steps_left = c.steps(c.duration_s) - 1
            self.creeps += 1
            return c.speed
        return None

    def path(self, waypoints: np.ndarray) -> np.ndarray:
        """The waypoints to steer by while creeping.

        The network's own when its last waypoint lies ``min_path`` or farther from the ego;
        else the same number of points straight ahead, ``min_path`` apart.
        """
        wp = np.asarray(waypoints, dtype=np.float64)
        if float(np.linalg.norm(wp[-1])) >= self.config.min_path:
            return wp
        straight = np.zeros_like(wp)
        straight[:, 0] = self.config.min_path * np.arange(1, len(wp) + 1)
        return straight
