"""Spawning and removing background vehicles: the density kept around the ego, spawn checks and
safe spawn speeds."""

from __future__ import annotations

import math

import numpy as np

from pcsg_bench.envs.actors.base import CYCLIST_DIMENSIONS, ActorKind, BackgroundVehicle, Dimensions
from pcsg_bench.envs.actors.traffic.buckets import INF, Entry

__all__ = ["Spawning"]

# Geometry of the background vehicles [m]: a car's length and width and a van's length are drawn
# from these ranges; cyclists (``CYCLIST_DIMENSIONS``) ride this far inside the lane's right edge.
CAR_LENGTH_RANGE = (4.2, 5.0)
CAR_WIDTH_RANGE = (1.8, 2.0)
CAR_HEIGHT = 1.5
VAN_LENGTH_RANGE = (6.0, 7.5)
VAN_WIDTH = 2.2
VAN_HEIGHT = 2.6
CYCLIST_EDGE_OFFSET = 0.7


class Spawning:
    """Spawning and removing background vehicles: the density kept around the ego, spawn checks and A mixin of :class:`~.manager.TrafficManager` (it reads the
    manager's world, config, lane tables and buckets)."""

    def new_vehicle(
        self,
        lane: int,
        s: float,
        speed: float | None = None,
        kind: str = ActorKind.CAR,
        desired_speed: float | None = None,
        next_connector: int | None = None,
    ) -> BackgroundVehicle:
        """Create, register and return a background vehicle at lane coordinates.

        Args:
            lane: Lane uid.
            s: Longitudinal position of its centre [m].
            speed: Initial speed [m/s] (default: its desired speed).
            kind: ``ActorKind.CAR`` or ``ActorKind.CYCLIST``.
            desired_speed: Free-road speed [m/s] (default: drawn from the config).
            next_connector: Movement at the next junction (default: drawn at random).
        """
        rng = self.world.rng
        c = self.config
        if kind == ActorKind.CYCLIST:
            v0 = desired_speed or float(rng.uniform(c.cyclist_speed_min, c.cyclist_speed_max))
            dims = CYCLIST_DIMENSIONS
            lateral = -(self.table.width[lane] / 2 - CYCLIST_EDGE_OFFSET)
        else:
            v0 = desired_speed or float(
                max(c.car_speed_min, rng.normal(c.car_speed_mean, c.car_speed_std))
            )
            dims = self._draw_car_dimensions()
            lateral = 0.0
        v = BackgroundVehicle(
            actor_id=self.world.next_actor_id(),
            kind=kind,
            lane=lane,
            s=s,
            speed=v0 if speed is None else speed,
            desired_speed=v0,
            length=dims.length,
            width=dims.width,
            height=dims.height,
            lateral=lateral,
        )
        v.road = self.world.road
        v.lane_index = self.info[lane].index
        v.lane = self.town.lanes[lane]
        v.next_connector = (
            next_connector if next_connector is not None else self._choose_connector(lane)
        )
        x, y, h = self.table.pose(lane, s, lateral)
        v.set_pose(x, y, h)
        self.vehicles.append(v)
        self.world.road.vehicles.append(v)
        return v

    def _draw_car_dimensions(self) -> Dimensions:
        """A car's dimensions, a van's or small truck's at ``van_fraction`` (the world's rng)."""
        rng = self.world.rng
        if rng.random() < self.config.van_fraction:
            return Dimensions(float(rng.uniform(*VAN_LENGTH_RANGE)), VAN_WIDTH, VAN_HEIGHT)
        return Dimensions(
            float(rng.uniform(*CAR_LENGTH_RANGE)), float(rng.uniform(*CAR_WIDTH_RANGE)), CAR_HEIGHT
        )

    def remove_vehicle(self, v: BackgroundVehicle) -> None:
        """Remove a background vehicle from the world."""
        self.vehicles.remove(v)
        self.world.road.vehicles.remove(v)

    def populate(self, initial: bool) -> None:
        """Keep the simulated disc around the ego at the target density.

        Args:
            initial: Fill the whole disc (at reset) instead of only its outer ring.
        """
        c = self.config
        center = self.world.focus_point()
        if center is None:
            return
        ex, ey = center
        limit = (c.radius + c.despawn_margin) ** 2
        t = self.world.time
        for v in list(self.vehicles):
            dx, dy = v.position[0] - ex, v.position[1] - ey
            if dx * dx + dy * dy > limit:
                self.remove_vehicle(v)
            elif v.static_wait_since is not None and t - v.static_wait_since > c.static_patience:
                self.remove_vehicle(v)  # no way around the obstacle: leave instead of a jam
                self.static_removals += 1
        if initial or t - self._spawn_budget_t >= c.spawn_interval:
            self._spawn_budget_t = t
            gx = self.table.gx[self._road_samples] - ex
            gy = self.table.gy[self._road_samples] - ey
            d2 = gx * gx + gy * gy
            inner = 0.0 if initial else c.spawn_min_radius**2
            self._candidates = self._road_samples[(d2 <= c.radius**2) & (d2 >= inner)]
            in_disc = int(np.count_nonzero(d2 <= c.radius**2))
            lane_km = in_disc * float(np.mean(self.table.step_arr)) / 1000.0
            self._target = round(c.vehicle_density * lane_km)
        missing = self._target - len(self.vehicles)
        if missing <= 0 or len(self._candidates) == 0:
            return
        rng = self.world.rng
        tries = (
            missing * c.spawn_tries_initial
            if initial
            else min(missing, c.spawn_max_per_round) * c.spawn_tries
        )
        for _ in range(tries):
            if len(self.vehicles) >= self._target:
                break
            g = int(self._candidates[int(rng.integers(len(self._candidates)))])
            lane = int(self.table.glane[g])
            s = float(self.table.gs[g])
            if self._spawn_ok(lane, s, ex, ey, initial):
                kind = ActorKind.CYCLIST if rng.random() < c.cyclist_fraction else ActorKind.CAR
                v = self.new_vehicle(lane, s, kind=kind)
                v.speed = self._safe_speed(v)
                self._insert_bucket(v)

    def _spawn_ok(self, lane: int, s: float, ex: float, ey: float, initial: bool) -> bool:
        c = self.config
        info = self.info[lane]
        length = self.table.length[lane]
        if s < c.spawn_lane_margin or s > length - c.spawn_lane_margin:
            return False
        if info.ends_at is not None and length - s < c.spawn_queue_clearance:
            return False  # not in a junction queue
        x, y, _ = self.table.pose(lane, s)
        if (x - ex) ** 2 + (y - ey) ** 2 < c.spawn_ego_clearance**2:
            return False
        # Current positions, not the buckets: vehicles may have changed lanes since they were built.
        for v in self.vehicles:
            dx, dy = v.position[0] - x, v.position[1] - y
            if dx * dx + dy * dy < (c.spawn_vehicle_clearance + v.half_length) ** 2:
                return False
        return True

    def _safe_speed(self, v: BackgroundVehicle) -> float:
        c = self.config
        lanes, offsets, _ = self._path(v, c.spawn_lookahead)
        gap, v_lead = self._leader(v, lanes, offsets, v.s + v.half_length, c.spawn_lookahead)
        if gap == INF:
            return v.target_speed * c.spawn_speed_fraction
        # Speed from which it can stop comfortably behind the leader.
        stop = math.sqrt(max(0.0, 2.0 * c.spawn_decel * max(gap - c.spawn_gap, 0.0)))
        return float(min(v.target_speed * c.spawn_speed_fraction, v_lead + stop))

    def _insert_bucket(self, v: BackgroundVehicle) -> None:
        lst = self.buckets.setdefault(v.lane_uid, [])
        lst.append(Entry(v.s - v.half_length, v.s + v.half_length, v.speed, v))
        lst.sort(key=lambda e: e.rear)
