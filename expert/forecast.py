"""What the expert may predict about other road users: their observable state and the map only.

A fair expert reads what CARLA's autopilot (and a careful human) can read: every actor's pose,
velocity, acceleration and extent, the light states, its own route and the map. It never reads
another vehicle's planned route or a scenario actor's script. So a vehicle is forecast

* along the lane it occupies, keeping its lateral offset in the lane;
* with its current acceleration: braking to a stop when it brakes (never reversing), otherwise
  accelerating up to the larger of its speed and the lane's speed limit;
* at a junction along **every** legal successor of its lane: nobody knows who will turn, so each
  movement it could make is a branch of the forecast (the expert yields if any branch conflicts);

and a pedestrian or a scripted cyclist (no lane) at constant velocity along its heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.envs.actors.base import BackgroundVehicle, RoadUser

if TYPE_CHECKING:
    from pcsg_bench.envs.road.town import Town

__all__ = ["ForecastConfig", "StateForecaster"]


@dataclass(frozen=True)
class ForecastConfig:
    """Limits of the state-only forecast.

    Attributes:
        max_lanes: Lanes followed per branch at most.
        max_branches: Branches per vehicle at most (3 movements at one junction, a few more when
            a second junction lies within the horizon).
        default_speed_limit: Speed limit of lanes that carry none [m/s].
    """

    max_lanes: int = 8
    max_branches: int = 9
    default_speed_limit: float = 20.0

    def __post_init__(self) -> None:
        if self.max_lanes < 1 or self.max_branches < 1:
            raise ValueError("ForecastConfig limits must be >= 1")


class StateForecaster:
    """Forecasts other road users from their observable state and the map.

    Args:
        town: The town (lanes, topology, speed limits).
        config: Limits of the forecast.
    """

    def __init__(self, town: Town, config: ForecastConfig | None = None) -> None:
        self.town = town
        self.config = config or ForecastConfig()
        self.table = town.table
        self.info = town.lane_info
        self.limit = [
            float(getattr(lane, "speed_limit", None) or self.config.default_speed_limit)
            for lane in town.lanes
        ]

    def travel(self, speed: float, accel: float, cap: float, times: np.ndarray) -> np.ndarray:
        """Distance covered at ``times`` keeping ``accel`` (stopping, never reversing; capped)."""
        if accel < 0.0 and speed > 0.0:
            tt = np.minimum(times, speed / -accel)
            return speed * tt + 0.5 * accel * tt * tt
        vmax = max(speed, cap)
        t_top = (vmax - speed) / accel if accel > 1e-6 else 0.0
        tt = np.minimum(times, t_top)
        return speed * tt + 0.5 * max(accel, 0.0) * tt * tt + vmax * np.maximum(times - t_top, 0.0)

    def branches(self, lane: int, distance: float) -> list[tuple[list[int], list[float]]]:
        """Every lane sequence from the start of ``lane`` covering ``distance`` metres.

        Returns ``(lanes, offsets)`` pairs, ``offsets[k]`` the path coordinate of the start of
        ``lanes[k]``; a lane with several successors (a stop line) forks the path.
        """
        cfg = self.config
        length = self.table.length
        done: list[tuple[list[int], list[float]]] = []
        stack = [([lane], [0.0])]
        while stack:
            lanes, offsets = stack.pop()
            cur = lanes[-1]
            end = offsets[-1] + length[cur]
            succ = self.info[cur].successors
            if end >= distance or not succ or len(lanes) >= cfg.max_lanes:
                done.append((lanes, offsets))
                continue
            room = cfg.max_branches - len(done) - len(stack)
            for nxt in succ[: max(1, room)]:
                stack.append(([*lanes, nxt], [*offsets, end]))
        return done

    def vehicle(self, v: BackgroundVehicle, times: np.ndarray) -> list[np.ndarray]:
        """Predicted centre positions ``(len(times), 2)`` of a vehicle, one array per branch."""
        times = np.asarray(times, dtype=np.float64)
        ds = self.travel(v.speed, v.accel, self.limit[v.lane_uid], times)
        target = v.s + ds
        out = []
        for lanes, offsets in self.branches(v.lane_uid, float(target[-1]) if len(ds) else v.s):
            off = np.asarray(offsets)
            k = np.clip(np.searchsorted(off, target, side="right") - 1, 0, len(lanes) - 1)
            lane_arr = np.asarray(lanes, dtype=np.int64)[k]
            x, y, _ = self.table.poses(lane_arr, target - off[k], v.lateral)
            out.append(np.stack([x, y], axis=1))
        return out

    @staticmethod
    def constant_velocity(actor: RoadUser, times: np.ndarray) -> np.ndarray:
        """Predicted positions ``(len(times), 2)`` of an actor keeping its velocity."""
        times = np.asarray(times, dtype=np.float64)
        c, s = math.cos(actor.heading), math.sin(actor.heading)
        x = float(actor.position[0]) + actor.speed * c * times
        y = float(actor.position[1]) + actor.speed * s * times
        return np.stack([x, y], axis=1)
