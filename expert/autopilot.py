"""The rule-based expert: a privileged autopilot in the style of the TransFuser autopilot.

It follows the dense route with TransFuser's PID controllers and plans its speed as the minimum
of a set of constraints, each with a reason (the *hazard flags* recorded in datasets):

* cruise speed, slower in turns and junctions (curvature-limited);
* traffic lights: stops at the stop line for red, and for yellow when it can stop comfortably
  (a once-per-cycle decision, like the background traffic's dilemma zone);
* stop signs: a full stop (< 0.1 m/s) before the line, then it goes when the junction is clear;
* vehicles, cyclists, obstacles and pedestrians: the nearest road user inside the ego's route
  corridor is a leader (IDM-like gap keeping), and short-horizon forecasts (2 s on roads, 4 s
  near junctions) that would enter the corridor while the ego occupies it make it yield. The
  forecasts use only what CARLA's autopilot can read (:mod:`pcsg_bench.expert.forecast`): a
  vehicle along the lane it occupies at its current acceleration and, at a junction, along every
  movement it could legally make; a pedestrian at constant velocity. A conflict inside a
  junction the ego has not entered is waited for at the stop line; inside one, the ego plans to
  clear it;
* lane changes of the route wait for a safe gap in the target lane;
* blocked lanes: on multi-lane roads it moves to the free neighbour lane to pass an obstacle
  and returns to its route lane afterwards, steering back if a vehicle closes in meanwhile.

Switches turn rules off (``obey_lights``, ``obey_stops``, ``yield_to_traffic``: the ``no-rules``
reference agent) or make it occasionally run a light or a stop sign (``violation_rate``: the
imperfect expert the paper's penalties are meant to correct).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent
from pcsg_bench.agents.controller import STEER_ERROR_SCALE, ControllerConfig, PIDController
from pcsg_bench.envs.actors.base import Actor, ActorKind, BackgroundVehicle, RoadUser
from pcsg_bench.envs.road.routes import RouteOption
from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.expert.expert_config import ExpertConfig
from pcsg_bench.expert.forecast import StateForecaster

__all__ = ["HAZARDS", "Expert", "ExpertConfig"]

HAZARDS = ("vehicle", "pedestrian", "red_light", "stop_sign")
VEHICLE_HAZARD, PEDESTRIAN_HAZARD, RED_LIGHT_HAZARD, STOP_SIGN_HAZARD = range(len(HAZARDS))
MERGED_LATERAL = 0.5  # [m] a move across lanes is over within this of the new lane's centre
# 2: state-only forecasts (pcsg_bench.expert.forecast); 3: the junction approach speed, firmer
# yellows, the flicker and tail holds at manipulated lights (benchmark version 3).
EXPERT_VERSION = "3"

# The ego's progress is searched among the dense route points this far behind / ahead of the last.
PROGRESS_BACK = 3
PROGRESS_AHEAD = 30
# Footprints in the route corridor [m]: actors count at least this wide; pedestrians this wide.
MIN_ACTOR_WIDTH = 0.5
PEDESTRIAN_HALF_WIDTH = 0.4
SAME_WAY_COS = 0.5  # a road user heading within 60° of the ego goes its way
LANE_SEARCH = 6.0  # [m] a parallel lane is looked up within this of the ego
MIN_STOP_DISTANCE = 0.1  # [m] the yellow-light deceleration is computed over at least this


class Expert(Agent):
    """The privileged rule-based expert (``expert`` in the agent registry).

    Args:
        config: Driving parameters (or keyword overrides of the defaults).
    """

    name = "expert"
    privileged = True
    sensors = None

    def __init__(self, config: ExpertConfig | None = None, **overrides: Any) -> None:
        base = config or ExpertConfig()
        if overrides:
            base = ExpertConfig(**{**base.to_dict(), **overrides})
        self.config = base
        self.env = None
        self.hazards = np.zeros(len(HAZARDS), dtype=np.uint8)
        self.target_speed = 0.0
        self.reason = ""

    # ------------------------------------------------------------------------ set up
    def bind(self, env: Any) -> None:
        """Attach to the env's new episode (world, route, criteria)."""
        self.env = env
        self.world = env.world
        self.route = env.route
        self.town = self.world.town
        route = self.route
        # TransFuser's gains with its 2 s integral window (n = 40 at CARLA's 20 Hz; 20 at our 10 Hz).
        n = max(2, round(self.config.pid_window / self.world.dt))
        gains = ControllerConfig()
        self._turn = PIDController(gains.turn_kp, gains.turn_ki, gains.turn_kd, n, python_mean=True)
        self._speed = PIDController(
            gains.speed_kp, gains.speed_ki, gains.speed_kd, n, python_mean=True
        )
        self._index = 0
        self._yellow: dict[tuple[int, int], bool] = {}
        self._yellow_seen: dict[int, float] = {}  # per junction: last time its light was yellow
        self._stopping_for: dict[int, float] = {}  # per junction: last time the ego stopped for it
        self._stop_served: set[int] = set()
        self._stopped_since: float | None = None
        self._lane_offset = 0.0
        self._pass_until = 0.0
        self._merge: tuple[float, int] | None = None  # (offset being left, lane merged into)
        seed = [self.config.seed, self.world.seed]
        self._rng = np.random.default_rng(seed)
        # Junctions along the route: dense index of the stop line (entry into the connector).
        self._junctions = []
        for k, ((j, arm, conn), (start, end)) in enumerate(
            zip(route.junctions, route.junction_spans(), strict=True)
        ):
            violate = (
                self.config.violation_rate > 0 and self._rng.random() < self.config.violation_rate
            )
            self._junctions.append((k, j, arm, conn, start, end, violate))
        # Curvature speed limit along the dense route.
        h = np.unwrap(route.dense_heading)
        curv = np.abs(np.gradient(h, route.dense_s, edge_order=1))
        k = self.config.curvature_window
        curv = np.convolve(curv, np.ones(k) / k, mode="same")
        vmax = np.sqrt(self.config.turn_lateral_acc / np.maximum(curv, 1e-4))
        self._vmax = np.minimum(vmax, self.config.cruise_speed)
        # Per dense point inside a junction, the route metres of that junction's stop line.
        self._entry_line = np.full(len(route.dense), np.nan)
        for _k, _j, _a, _c, start, end, _v in self._junctions:
            self._entry_line[start : end + 1] = route.dense_s[start]
        self._in_junction = ~np.isnan(self._entry_line)
        self._vmax = np.where(
            self._in_junction, np.minimum(self._vmax, self.config.junction_speed), self._vmax
        )
        # Slow on the last metres before each junction (walkers step out at its corners).
        for _k, _j, _a, _c, start, _end, _v in self._junctions:
            line = route.dense_s[start]
            near = (route.dense_s > line - self.config.approach_range) & (route.dense_s <= line)
            self._vmax[near] = np.minimum(self._vmax[near], self.config.approach_speed)
        self._forecaster = StateForecaster(self.town)
        # The route's lane changes: (route metres where the move starts, road option).
        opt = route.dense_option
        change = (opt == RouteOption.CHANGELANELEFT) | (opt == RouteOption.CHANGELANERIGHT)
        starts = np.flatnonzero(change & ~np.concatenate([[False], change[:-1]]))
        self._changes = [(float(route.dense_s[i]), int(opt[i])) for i in starts]

    def reset(self, route_info: dict) -> None:
        if self.env is None:
            raise RuntimeError("the expert is privileged: bind(env) must be called before reset()")

    # ---------------------------------------------------------------------- geometry
    def _progress(self) -> tuple[int, float, float]:
        """Dense index, route distance of the ego's centre and its lateral offset (left +)."""
        route, ego = self.route, self.world.ego
        x, y = float(ego.position[0]), float(ego.position[1])
        lo = max(0, self._index - PROGRESS_BACK)
        hi = min(len(route.dense), self._index + PROGRESS_AHEAD)
        seg = route.dense[lo:hi]
        d2 = (seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2
        i = lo + int(np.argmin(d2))
        self._index = i
        h = route.dense_heading[i]
        dx, dy = x - route.dense[i, 0], y - route.dense[i, 1]
        along = dx * math.cos(h) + dy * math.sin(h)
        lateral = -dx * math.sin(h) + dy * math.cos(h)
        return i, float(route.dense_s[i] + along), lateral

    # ------------------------------------------------------------------------- act
    def act(self, obs: dict) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("the expert is privileged: bind(env) must be called before act()")
        cfg = self.config
        _world, route, ego = self.world, self.route, self.world.ego
        idx, s_ego, lateral = self._progress()
        speed = ego.speed
        front = s_ego + 0.5 * ego.LENGTH
        hazards = np.zeros(len(HAZARDS), dtype=np.uint8)
        reasons = []
        # Curve / junction speed over the braking distance ahead.
        braking = speed * speed / (2 * cfg.comfort_decel)
        horizon = int(max(cfg.curve_lookahead, braking + cfg.curve_lookahead))
        ahead = slice(idx, min(idx + horizon, len(route.dense)))
        dist_ahead = route.dense_s[ahead] - s_ego
        v_curve = np.sqrt(
            self._vmax[ahead] ** 2
            + 2 * cfg.comfort_decel * np.maximum(dist_ahead - cfg.curve_margin, 0.0)
        )
        target = float(min(self._vmax[idx], v_curve.min()))
        # Stop points (route distance where the front must stop), with their hazard flag.
        stops: list[tuple[float, int, str]] = []
        self._passing(idx, s_ego, lateral)
        self._junction_rules(front, speed, stops)
        self._route_lane_change(idx, front, stops)
        leader = self._traffic(idx, s_ego, front, speed, stops)
        for s_stop, flag, why in stops:
            d = s_stop - front
            v_allowed = math.sqrt(2.0 * cfg.comfort_decel * max(d, 0.0)) if d > 0 else 0.0
            if d < cfg.stop_reached:
                v_allowed = 0.0
            if v_allowed < target:
                target = v_allowed
                reasons.append(why)
            if v_allowed < max(speed, cfg.hazard_min_speed) + cfg.hazard_margin and flag >= 0:
                hazards[flag] = 1
        if leader is not None:
            gap, v_lead, flag = leader
            desired = cfg.min_gap + max(speed, 0.0) * cfg.time_gap
            v_follow = max(0.0, v_lead + (gap - desired) * cfg.follow_gain)
            if gap < cfg.min_gap:
                v_follow = 0.0
            if v_follow < target:
                target = v_follow
                reasons.append("leader")
            if v_follow < speed + cfg.hazard_margin:
                hazards[flag] = 1
        target = max(target, 0.0)
        self.target_speed = target
        self.hazards = hazards
        self.reason = reasons[-1] if reasons else "cruise"
        steer = self._steer(idx, s_ego, speed)
        throttle, brake = self._pedals(speed, target)
        return np.array([steer, throttle, brake], dtype=np.float32)

    # ----------------------------------------------------------------- control loops
    def _steer(self, idx: int, s_ego: float, speed: float) -> float:
        cfg = self.config
        route, ego = self.route, self.world.ego
        look = cfg.near_target + cfg.far_target * speed
        k = int(np.searchsorted(route.dense_s, s_ego + look))
        k = min(max(k, idx + 1), len(route.dense) - 1)
        tx, ty = route.dense[k]
        if self._lane_offset:
            h = route.dense_heading[k]
            tx -= self._lane_offset * math.sin(h)
            ty += self._lane_offset * math.cos(h)
        rx, ry = ego.rear_axle
        angle = math.atan2(ty - ry, tx - rx) - ego.heading
        angle = (angle + math.pi) % (2 * math.pi) - math.pi
        # TransFuser: error = angle to the aim point / 90°, positive to the right.
        steer = self._turn.step(-math.degrees(angle) / STEER_ERROR_SCALE)
        return float(np.clip(steer, -1.0, 1.0))

    def _pedals(self, speed: float, target: float) -> tuple[float, float]:
        cfg = self.config
        if target < cfg.stop_target and speed < cfg.hold_speed:
            self._speed.step(0.0)
            return 0.0, 1.0
        if speed > target + cfg.brake_margin or target < cfg.stop_target:
            self._speed.step(0.0)
            over = speed - target
            brake = float(np.clip(cfg.brake_base + cfg.brake_gain * over, 0.0, 1.0))
            return 0.0, brake
        delta = float(np.clip(target - speed, 0.0, cfg.clip_delta))
        throttle = float(np.clip(self._speed.step(delta), 0.0, cfg.max_throttle))
        return throttle, 0.0

    # ------------------------------------------------------------- lights and signs
    def _junction_rules(self, front: float, speed: float, stops: list) -> None:
        cfg = self.config
        world, route = self.world, self.route
        t = world.time
        tail = front - self.world.ego.LENGTH - cfg.light_tail
        for k, j, arm, _conn, start, _end, violate in self._junctions:
            s_line = float(route.dense_s[start])
            d = s_line - front
            # A standing ego whose tail has not crossed the line yet still answers to its light
            # (LB1.0's red-light test checks the tail): it waits for green rather than drive
            # its tail over the line on red.
            held = speed < cfg.hold_speed and tail < s_line
            if (d < -cfg.line_passed and not held) or d > cfg.junction_range:
                continue
            junction = self.town.junctions[j]
            if junction.control == "signal" and cfg.obey_lights and not violate:
                why = self._light_stop(j, arm, d, speed, t)
                if why is not None:
                    stops.append((s_line - cfg.stop_margin, RED_LIGHT_HAZARD, why))
                    self._stopping_for[j] = t
            if (
                junction.arms[arm].stop_controlled
                and cfg.obey_stops
                and not violate
                and k not in self._stop_served
            ):
                if speed < cfg.stopped_speed and d < cfg.stop_margin + cfg.stop_sign_reach:
                    if self._stopped_since is None:
                        self._stopped_since = t
                    if t - self._stopped_since >= cfg.stop_hold:
                        self._stop_served.add(k)
                        self._stopped_since = None
                        continue
                else:
                    self._stopped_since = None
                stops.append((s_line - cfg.stop_margin, STOP_SIGN_HAZARD, "stop_sign"))
            break  # only the next junction matters

    def _light_stop(self, j: int, arm: str, d: float, speed: float, t: float) -> str | None:
        """Why the ego must stop for junction ``j``'s light (``None``: it may go).

        Red: stop. Yellow: stop when it can with at most ``yellow_decel`` (decided once per
        yellow onset), or when it was stopping for this light moments ago. Green: go, unless it
        follows a yellow the ego was stopping for by less than ``flicker_hold``: LB1.0's
        overlapping ``TrafficLightManipulator``s flick a yellow back to green for a moment
        (each one that starts sets the ego's light green), and the next change is to red.
        """
        cfg, world = self.config, self.world
        state = world.signals.state(j, arm, t)
        stopping = t - self._stopping_for.get(j, -math.inf) <= cfg.flicker_hold
        if state == RED:
            return "red_light"
        if state == YELLOW:
            self._yellow_seen[j] = t
            key = (j, world.signals.cycle_index(j, t))
            if key not in self._yellow:
                need = speed * speed / (2.0 * max(d - cfg.stop_margin, MIN_STOP_DISTANCE))
                self._yellow[key] = need <= cfg.yellow_decel or stopping
            return "yellow_light" if self._yellow[key] else None
        if state == GREEN:
            flicker = t - self._yellow_seen.get(j, -math.inf) <= cfg.flicker_hold
            return "yellow_light" if flicker and stopping else None
        return "red_light"

    def _route_lane_change(self, idx: int, front: float, stops: list) -> None:
        """Wait before a lane change of the route until the target lane has a safe gap."""
        info = self.town.lane_info
        for s_change, option in self._changes:
            d = s_change - front
            if d < -1.0 or d > self.config.lane_change_range:
                continue
            lane = int(self.route.dense_lane[idx])
            side = info[lane].left if option == RouteOption.CHANGELANELEFT else info[lane].right
            if side is not None and not self._lane_free(side):
                stops.append((s_change, VEHICLE_HAZARD, "lane_change"))
            return

    # ------------------------------------------------------------------- road users
    def _traffic(
        self, idx: int, s_ego: float, front: float, speed: float, stops: list
    ) -> tuple[float, float, int] | None:
        """The leader in the route corridor, and yielding stop points from forecasts."""
        cfg = self.config
        ego = self.world.ego
        reach = max(cfg.corridor_min, speed * cfg.corridor_time + cfg.corridor_base)
        path, path_s = self._corridor(idx, reach)
        horizon = cfg.forecast_junction if self._near_junction(idx, front) else cfg.forecast_road
        times = np.arange(0.0, horizon + 1e-9, cfg.forecast_step)
        half_ego = 0.5 * ego.WIDTH + cfg.corridor_margin
        leader: tuple[float, float, int] | None = None
        for a in self._road_users_near(reach):
            flag = PEDESTRIAN_HAZARD if a.kind == ActorKind.PEDESTRIAN else VEHICLE_HAZARD
            # Where is it now relative to the corridor?
            pts = _footprint(a)
            d2 = (pts[:, None, 0] - path[None, :, 0]) ** 2 + (
                pts[:, None, 1] - path[None, :, 1]
            ) ** 2
            inside = d2 < (half_ego + cfg.leader_margin) ** 2
            if inside.any():
                leader = self._nearer_leader(leader, a, flag, inside, path_s, idx, front)
                continue
            if not cfg.yield_to_traffic or a.speed < cfg.yield_min_speed:
                continue
            stop = self._yield_stop(a, flag, half_ego, path, path_s, idx, front, s_ego, times)
            if stop is not None:
                stops.append(stop)
        return leader

    def _corridor(self, idx: int, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """The dense route points ``reach`` ahead (shifted to the passing lane) and their metres."""
        route = self.route
        hi = min(len(route.dense), idx + int(reach) + 2)
        path = route.dense[idx:hi]
        path_s = route.dense_s[idx:hi]
        if self._lane_offset:
            hh = route.dense_heading[idx:hi]
            path = path + self._lane_offset * np.stack([-np.sin(hh), np.cos(hh)], axis=1)
        return path, path_s

    def _near_junction(self, idx: int, front: float) -> bool:
        """Whether the ego is near a junction of its route's (the longer forecast applies)."""
        cfg, route = self.config, self.route
        return any(
            -cfg.junction_near_after < route.dense_s[start] - front < cfg.junction_near
            or start <= idx <= end
            for _k, _j, _a, _c, start, end, _v in self._junctions
        )

    def _road_users_near(self, reach: float) -> list[RoadUser]:
        """Vehicles, standing pedestrians and static obstacles within ``reach`` of the ego."""
        world, ego = self.world, self.world.ego
        ex, ey = float(ego.position[0]), float(ego.position[1])
        vehicle_reach = reach + self.config.vehicle_search_margin
        actors: list[RoadUser] = []
        for v in world.traffic.vehicles:
            if abs(v.position[0] - ex) < vehicle_reach and abs(v.position[1] - ey) < vehicle_reach:
                actors.append(v)
        for p in world.pedestrians.peds:
            if (
                p.down_until < 0
                and abs(p.position[0] - ex) < reach
                and abs(p.position[1] - ey) < reach
            ):
                actors.append(p)
        for ob in world.obstacles:
            if abs(ob.position[0] - ex) < reach and abs(ob.position[1] - ey) < reach:
                actors.append(ob)
        return actors

    def _nearer_leader(
        self,
        leader: tuple[float, float, int] | None,
        a: RoadUser,
        flag: int,
        inside: np.ndarray,
        path_s: np.ndarray,
        idx: int,
        front: float,
    ) -> tuple[float, float, int] | None:
        """``(gap, speed along the route, hazard)`` of ``a`` in the corridor if nearer than
        ``leader``, else ``leader``."""
        ego = self.world.ego
        cols = np.flatnonzero(inside.any(axis=0))
        s_hit = float(path_s[cols[0]]) - 0.5  # its nearest part along the route
        gap = s_hit - front
        if gap > -0.5 * ego.LENGTH:
            # Speed along the route.
            h_route = self.route.dense_heading[idx + cols[0]]
            v_along = a.speed * math.cos(a.heading - h_route)
            if leader is None or gap < leader[0]:
                return (max(gap, 0.0), max(v_along, 0.0), flag)
        return leader

    def _yield_stop(
        self,
        a: RoadUser,
        flag: int,
        half_ego: float,
        path: np.ndarray,
        path_s: np.ndarray,
        idx: int,
        front: float,
        s_ego: float,
        times: np.ndarray,
    ) -> tuple[float, int, str] | None:
        """The stop point ``(route metres, hazard, reason)`` for a road user outside the corridor
        that is forecast to enter it while the ego is there, if any."""
        ego = self.world.ego
        ex, ey = float(ego.position[0]), float(ego.position[1])
        # A road user behind us going our way will follow us: it is not ours to yield to.
        rel_x = (a.position[0] - ex) * math.cos(ego.heading) + (a.position[1] - ey) * math.sin(
            ego.heading
        )
        if rel_x < 0.0 and math.cos(a.heading - ego.heading) > SAME_WAY_COS:
            return None
        # Forecast from its state (every movement it could make): does it enter the corridor
        # while the ego is there?
        if isinstance(a, BackgroundVehicle):
            branches = self._forecaster.vehicle(a, times)
        else:
            branches = [self._forecaster.constant_velocity(a, times)]
        kind = a.kind
        half = (
            0.5 * max(a.WIDTH, MIN_ACTOR_WIDTH)
            if kind != ActorKind.PEDESTRIAN
            else PEDESTRIAN_HALF_WIDTH
        )
        rad = (
            half_ego
            + half
            + (0.5 * a.LENGTH if kind in (ActorKind.CAR, ActorKind.CYCLIST) else 0.0)
        )
        pedestrian = flag == PEDESTRIAN_HAZARD
        why = "yield_pedestrian" if pedestrian else "yield_vehicle"
        for forecast in branches:
            stop_at = self._conflict_stop(
                forecast, path, path_s, idx, front, s_ego, rad, times, vehicle=not pedestrian
            )
            if stop_at is not None:
                return (stop_at, flag, why)
        return None

    def _conflict_stop(
        self,
        forecast: np.ndarray,
        path: np.ndarray,
        path_s: np.ndarray,
        idx: int,
        front: float,
        s_ego: float,
        rad: float,
        times: np.ndarray,
        vehicle: bool = True,
    ) -> float | None:
        """Where to stop for a forecast that enters the corridor while the ego is there, if any.

        A conflict inside a junction the ego has not entered yet is waited for at its stop line,
        as a careful driver does, not in the junction box.
        """
        cfg, ego = self.config, self.world.ego
        v_ego = max(ego.speed, cfg.conflict_min_speed)
        line = self._entry_line[idx]
        if vehicle and line == line and front >= line:
            # Inside the junction, with respect to vehicles: plan to clear it at junction speed
            # rather than stall in the box (slowing down would only lengthen the time it stays
            # in everyone's way). Pedestrians on a crosswalk are always given way.
            v_ego = max(ego.speed, cfg.junction_speed)
        fd2 = (forecast[:, None, 0] - path[None, :, 0]) ** 2 + (
            forecast[:, None, 1] - path[None, :, 1]
        ) ** 2
        hit = fd2 < rad * rad
        if not hit.any():
            return None
        ti, ci = np.nonzero(hit)  # in time order
        if float(path_s[ci[ti == ti[0]].max()]) < front - 1.0:
            # It enters our corridor behind us (every point it first reaches is behind our
            # front): it follows us, it is not in our way. One that first reaches points on
            # both sides of our front is walking into it.
            return None
        for tk, ck in zip(ti, ci, strict=True):
            s_pt = float(path_s[ck])
            if s_pt < front - 1.0:
                continue  # behind our front: not in our way
            t_in = (s_pt - front) / v_ego - cfg.conflict_window
            t_out = (s_pt - s_ego + 0.5 * ego.LENGTH) / v_ego + cfg.conflict_window
            if t_in <= times[tk] <= t_out:
                stop_at = s_pt - rad - 1.0
                conflict_line = self._entry_line[idx + ck]
                if conflict_line == conflict_line and front < conflict_line:  # in a junction ahead
                    stop_at = min(stop_at, conflict_line - cfg.stop_margin)
                return stop_at
        return None

    # ---------------------------------------------------------------- passing lanes
    def _passing(self, idx: int, s_ego: float, lateral: float) -> None:
        """Pass a static obstacle blocking the route lane through a free parallel lane.

        Starts when obstacles lie in the route lane within 30 m on a multi-lane road (a car and
        its cones are passed in one go: the far end of all of them counts) and the neighbour lane
        has a safe gap; ends once the ego's rear is 6 m past them and the route lane has a safe
        gap again. Each move across is watched until the ego is in the new lane: if a vehicle
        closes in there meanwhile, the ego steers back where it came from.
        """
        route, ego = self.route, self.world.ego
        cfg = self.config
        info = self.town.lane_info
        lane = int(route.dense_lane[idx])
        if self._merge is not None:
            leaving, target = self._merge
            if abs(lateral - self._lane_offset) < MERGED_LATERAL:
                self._merge = None
            elif not self._lane_free(target):
                self._lane_offset, self._merge = leaving, None
            return
        if self._lane_offset:
            if s_ego - 0.5 * ego.LENGTH > self._pass_until and self._lane_free(lane):
                self._merge = (self._lane_offset, lane)
                self._lane_offset = 0.0
            return
        if self._in_junction[idx] or info[lane].kind != "road":
            return
        hit = self._static_ahead(idx, s_ego, cfg.pass_range)
        if hit is None:
            return
        width = self.town.table.width[lane]
        for side, sign in ((info[lane].left, 1.0), (info[lane].right, -1.0)):
            if side is not None and self._lane_free(side):
                self._merge = (0.0, side)
                self._lane_offset = sign * width
                self._pass_until = hit + cfg.pass_clearance
                return

    def _static_ahead(self, idx: int, s_ego: float, reach: float) -> float | None:
        """Route distance of the far end of the static obstacles in the route lane ahead, if any."""
        route = self.route
        hi = min(len(route.dense), idx + int(reach) + 1)
        seg, seg_s = route.dense[idx:hi], route.dense_s[idx:hi]
        half = 0.5 * self.world.ego.WIDTH + self.config.corridor_margin
        far = None
        for ob in self.world.obstacles:
            pts = _footprint(ob)
            d2 = (pts[:, None, 0] - seg[None, :, 0]) ** 2 + (pts[:, None, 1] - seg[None, :, 1]) ** 2
            cols = np.flatnonzero((d2 < half * half).any(axis=0))
            if len(cols):
                end = float(seg_s[cols[-1]])
                far = end if far is None else max(far, end)
        return far

    def _lane_free(self, lane: int) -> bool:
        """Gap acceptance in a parallel lane (vehicles there, from the traffic buckets)."""
        cfg = self.config
        ego = self.world.ego
        hits = [
            h
            for h in self.town.table.locate(
                float(ego.position[0]), float(ego.position[1]), LANE_SEARCH
            )
            if h.lane == lane
        ]
        if not hits:
            return False
        s = hits[0].s
        half = 0.5 * ego.LENGTH
        for e in self.world.traffic.buckets.get(lane, ()):
            if e.actor is ego:
                continue
            ahead = e.rear - (s + half)
            behind = (s - half) - e.front
            if ahead >= 0:
                if ahead < cfg.lane_gap + max(0.0, ego.speed - e.speed) * cfg.lane_gap_ahead_time:
                    return False
            elif behind >= 0:
                if behind < cfg.lane_gap + max(0.0, e.speed - ego.speed) * cfg.lane_gap_behind_time:
                    return False
            else:
                return False
        return True


def _footprint(a: Actor) -> np.ndarray:
    """Centre, corners and side mid-points of an actor's footprint (7, 2)."""
    c, s = math.cos(a.heading), math.sin(a.heading)
    hl, hw = 0.5 * a.LENGTH, 0.5 * a.WIDTH
    local = ((0.0, 0.0), (hl, hw), (hl, -hw), (-hl, hw), (-hl, -hw), (hl, 0.0), (-hl, 0.0))
    x, y = float(a.position[0]), float(a.position[1])
    return np.array([(x + px * c - py * s, y + px * s + py * c) for px, py in local])


def no_rules_expert(**overrides: Any) -> Expert:
    """The ``no-rules`` reference agent: the expert with lights, stop signs and yielding off.

    It still keeps its distance to whatever is inside its route corridor; it only stops caring
    about the rules and about road users that have not yet entered its path.
    """
    agent = Expert(obey_lights=False, obey_stops=False, yield_to_traffic=False, **overrides)
    agent.name = "no-rules"
    return agent
