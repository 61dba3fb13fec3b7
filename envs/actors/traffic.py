"""Background traffic: spawning around the ego, car following, junction rules, lane changes.

Vehicles move along lanes (see :class:`pcsg_bench.envs.actors.base.BackgroundVehicle`). Each step:

1. Every road user is entered in per-lane *buckets* ordered by position: vehicles in their lane
   (both lanes while changing lanes), the ego in every lane under it, pedestrians on the road in
   every lane they stand in or will reach within 1.5 s, static obstacles once.
2. Each vehicle plans its path (current lane, next lanes, its chosen connector at the next
   junction) and takes the minimum IDM acceleration over its *virtual leaders*: the first object
   ahead on the path, a lower speed limit ahead (curves), the stop line when it must stop, and
   the start of a junction conflict zone when it must yield.
3. Junction rules decide whether a vehicle must stop or yield: signals (stop on red, on yellow
   when it can stop at <= ``yellow_decel``; permissive left turns yield to oncoming traffic),
   stop signs (full stop, then first-come first-served at all-way stops or gap acceptance at
   two-way stops), priority roads and priority to the right (gap acceptance by arrival time).
   Vehicles already in a junction yield only to vehicles that entered before them or that occupy
   a conflict zone, which gives a total order and avoids deadlocks. A vehicle does not enter when
   its exit lane has no room ("don't block the box").
4. Vehicles change lane when their next turn needs another lane, and to pass obstacles, cyclists
   and stopped vehicles on multi-lane roads, with gap acceptance in the target lane.

Vehicles are simulated within ``radius`` of the ego (spawned beyond ``spawn_min_radius`` after the
first step, removed beyond ``radius + despawn_margin``), at ``vehicle_density`` vehicles per km of
lane, so the cost per step does not grow with the town's size.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from pcsg_bench.envs.actors.base import (
    CYCLIST_DIMENSIONS,
    ActorKind,
    BackgroundVehicle,
    Dimensions,
    JunctionUser,
    RoadUser,
)
from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.road.signals import RED, YELLOW
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE, Conflict

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["TrafficConfig", "TrafficManager"]

INF = float("inf")
RUNNER_GIVE_UP_SPEED = 1.0  # [m/s] a scenario runner slowed below this before its junction quits

# Geometry of the background vehicles [m]: a car's length and width and a van's length are drawn
# from these ranges; cyclists (``CYCLIST_DIMENSIONS``) ride this far inside the lane's right edge.
CAR_LENGTH_RANGE = (4.2, 5.0)
CAR_WIDTH_RANGE = (1.8, 2.0)
CAR_HEIGHT = 1.5
VAN_LENGTH_RANGE = (6.0, 7.5)
VAN_WIDTH = 2.2
VAN_HEIGHT = 2.6
CYCLIST_EDGE_OFFSET = 0.7
# Extents and tolerances along a lane [m].
PEDESTRIAN_EXTENT = 0.4  # half the stretch of lane a pedestrian on the road blocks
CONTACT_GAP = 0.05  # a bumper gap this small is a contact: the IDM brakes at its maximum
AHEAD_TOLERANCE = 0.5  # a road user reaching this far behind a front still counts as ahead
LEADER_MATCH = 0.5  # the leader is the static obstacle when their gaps agree within this
ZONE_TOLERANCE = 0.3  # a front this far into a conflict zone is in it (it clears the zone)
MIN_BRAKING_DISTANCE = 0.5  # curve speeds are reached over at least this distance
MIN_STOP_DISTANCE = 0.1  # the yellow-light deceleration is computed over at least this distance
# The ego takes part in a junction's rules from a lane it is within this of the edge of, heading
# within this angle of it.
EGO_APPROACH_MARGIN = 0.5
EGO_APPROACH_HEADING = math.radians(50)
MAX_PATH_LANES = 10  # lanes planned ahead at most
IMPLAUSIBLE_ACCEL = 10  # [m/s2] a speed gain above this in one step is counted as an anomaly


class _Participant(NamedTuple):
    """A road user that matters for yielding at one junction (see ``_junction_participants``)."""

    actor: JunctionUser
    connector: int  # the connector it is on or may take (-1: unknown)
    inside: bool  # on the connector (else on the approach)
    d: float  # inside: its s on the connector; approaching: its front's distance to the line [m]


class _Entry:
    """A road user's extent along one lane (bucket element)."""

    __slots__ = ("actor", "front", "rear", "speed")

    def __init__(self, rear: float, front: float, speed: float, actor: RoadUser) -> None:
        self.rear = rear
        self.front = front
        self.speed = speed
        self.actor = actor


class TrafficManager:
    """Owns and steps the background vehicles of a world.

    Args:
        world: The world (town, lane table, signals, ego, pedestrians, generator).
        config: Traffic parameters.
    """

    IDM_A = BackgroundVehicle.COMFORT_ACC_MAX  # 3 m/s2
    IDM_B = -BackgroundVehicle.COMFORT_ACC_MIN  # 5 m/s2
    IDM_T = BackgroundVehicle.TIME_WANTED  # 1.5 s
    IDM_DELTA = BackgroundVehicle.DELTA  # 4

    def __init__(self, world: World, config: TrafficConfig) -> None:
        self.world = world
        self.config = config
        self.town = world.town
        self.table = world.town.table
        self.info = world.town.lane_info
        self.vehicles: list[BackgroundVehicle] = []
        self.crash_count = 0
        self.red_light_runs = 0
        self.scripted_red_light_runs = 0  # scenario vehicles (S7-S9) running red on purpose
        self.reverse_events = 0
        self.max_static_wait = 0.0  # longest time a vehicle stood behind a static obstacle [s]
        self.static_removals = 0  # vehicles removed after static_patience behind an obstacle
        self.buckets: dict[int, list[_Entry]] = {}
        # Each vehicle's lane state and pose at the start of the step (undo_step).
        self._before: dict[int, tuple] = {}
        self.static_entries: dict[int, list[_Entry]] = {}
        self.lane_vmax = [self._lane_vmax(u) for u in range(len(self.info))]
        self._sqrt_ab = 2.0 * math.sqrt(self.IDM_A * self.IDM_B)
        self._road_samples = np.flatnonzero(
            np.isin(self.table.glane, np.asarray(self.town.road_lanes(), dtype=np.int64))
        )
        self._spawn_budget_t = -INF
        self._target = 0

    # ------------------------------------------------------------------ construction
    def _lane_vmax(self, uid: int) -> float:
        lane = self.town.lanes[uid]
        default = self.config.default_speed_limit
        limit = float(getattr(lane, "speed_limit", default) or default)
        radius = getattr(lane, "radius", None)
        if radius:
            limit = min(limit, math.sqrt(self.config.turn_lateral_acc * float(radius)))
        return limit

    def add_static(self, actor: RoadUser, lanes: list[tuple[int, float]]) -> None:
        """Enter a static obstacle in the buckets of the lanes it blocks (``(lane, s)`` pairs)."""
        extent = 0.5 * max(actor.LENGTH, actor.WIDTH)
        for lane, s in lanes:
            self.static_entries.setdefault(lane, []).append(
                _Entry(s - extent, s + extent, 0.0, actor)
            )
            self.static_entries[lane].sort(key=lambda e: e.rear)

    def remove_static(self, actor: RoadUser) -> None:
        """Take a static obstacle out of the buckets of every lane it blocks."""
        for lane in list(self.static_entries):
            kept = [e for e in self.static_entries[lane] if e.actor is not actor]
            if kept:
                self.static_entries[lane] = kept
            else:
                del self.static_entries[lane]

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

    # ----------------------------------------------------------------------- routing
    def _upcoming_arm(self, lane: int) -> tuple[int, str] | None:
        """The junction arm at the end of the road a lane belongs to (None inside junctions)."""
        info = self.info[lane]
        if info.kind == "connector":
            return None
        chain = self.town.roads[info.road].lanes[info.direction][info.lane_pos]
        return self.info[chain[-1]].ends_at

    def _choose_connector(self, lane: int) -> int | None:
        """Draw the movement at the junction ahead of a road lane (any lane of the approach)."""
        end = self._upcoming_arm(lane)
        if end is None:
            return None
        j, arm = end
        junction = self.town.junctions[j]
        cands = [c for c in junction.connectors if self.info[c].from_arm == arm]
        if not cands:
            return None
        c = self.config
        p_move = {
            "left": c.turn_left_prob,
            "right": c.turn_right_prob,
            "straight": 1.0 - c.turn_left_prob - c.turn_right_prob,
        }
        moves = sorted({self.info[k].movement for k in cands})
        weights = np.asarray([p_move[m] for m in moves], dtype=float)
        if weights.sum() <= 0:
            weights = np.ones(len(moves))
        move = moves[int(self.world.rng.choice(len(moves), p=weights / weights.sum()))]
        options = [k for k in cands if self.info[k].movement == move]
        # Prefer a connector from the vehicle's own lane position (no lane change needed).
        pos = self.info[lane].lane_pos
        own = [k for k in options if self.info[k].lane_pos == pos]
        pool = own or options
        return pool[int(self.world.rng.integers(len(pool)))]

    def _path(self, v: BackgroundVehicle, lookahead: float) -> tuple[list[int], list[float], bool]:
        """Lanes ahead of a vehicle with the path coordinate of each lane's start.

        Returns:
            ``(lanes, offsets, blocked)``; ``blocked`` is True when the path ends at a stop line
            because the planned connector leaves from another lane (a lane change is pending).
        """
        lanes = [v.lane_uid]
        offsets = [0.0]
        length = self.table.length
        covered = length[v.lane_uid] - v.s
        cur = v.lane_uid
        info = self.info
        # Only the next junction is planned: a vehicle inside a junction has not chosen its next
        # movement yet, and once the planned connector is on the path the search stops at the
        # following stop line.
        planned_used = info[cur].kind == "connector"
        while covered < lookahead and len(lanes) < MAX_PATH_LANES:
            ci = info[cur]
            if ci.ends_at is not None:
                if planned_used:
                    break
                c = v.next_connector
                if c is None or c not in ci.successors:
                    return lanes, offsets, c is not None
                nxt = c
                planned_used = True
            elif ci.successors:
                nxt = ci.successors[0]
            else:
                break
            offsets.append(offsets[-1] + length[cur])
            lanes.append(nxt)
            covered += length[nxt]
            cur = nxt
        return lanes, offsets, False

    # ------------------------------------------------------------------------ buckets
    def _build_buckets(self) -> None:
        buckets: dict[int, list[_Entry]] = {k: list(v) for k, v in self.static_entries.items()}
        for v in self.vehicles:
            hl = v.half_length
            buckets.setdefault(v.lane_uid, []).append(_Entry(v.s - hl, v.s + hl, v.speed, v))
            if v.prev_lane is not None:
                buckets.setdefault(v.prev_lane, []).append(_Entry(v.s - hl, v.s + hl, v.speed, v))
        world = self.world
        ego = world.ego
        if ego is not None:
            ext_l, ext_w = 0.5 * ego.LENGTH, 0.5 * ego.WIDTH
            for hit in world.ego_lane_hits:
                if abs(hit.lateral) > self.table.width[hit.lane] / 2 + ext_w:
                    continue
                dh = ego.heading - hit.heading
                ext = abs(ext_l * math.cos(dh)) + abs(ext_w * math.sin(dh))
                buckets.setdefault(hit.lane, []).append(
                    _Entry(hit.s - ext, hit.s + ext, ego.speed * math.cos(dh), ego)
                )
        for ped, lane, s in world.pedestrians.on_road_entries():
            buckets.setdefault(lane, []).append(
                _Entry(s - PEDESTRIAN_EXTENT, s + PEDESTRIAN_EXTENT, 0.0, ped)
            )
        for lst in buckets.values():
            lst.sort(key=lambda e: e.rear)
        self.buckets = buckets

    # --------------------------------------------------------------------- stepping
    def step(self, dt: float) -> None:
        """Decide and integrate every background vehicle for one step of ``dt`` seconds."""
        t = self.world.time
        self._build_buckets()
        self._participants = self._junction_participants()
        for v in self.vehicles:
            if v.speed < self.config.stopped_speed:
                if v.stopped_since is None:
                    v.stopped_since = t
            else:
                v.stopped_since = None
        for v in self.vehicles:
            if v.crashed_until > t:
                v.act({"acceleration": -BackgroundVehicle.MAX_DECEL})
                continue
            v.act({"acceleration": self._decide(v, t, dt)})
        self._before = {
            v.actor_id: (v.lane_uid, v.s, v.lateral, v.prev_lane, v.lane_change_undo, v.pose())
            for v in self.vehicles
        }
        for v in self.vehicles:
            v0 = v.speed
            v.step(dt)
            if v.speed < 0 or (v0 > 0 and v.speed > v0 + IMPLAUSIBLE_ACCEL * dt):
                self.reverse_events += 1
            self._advance_lanes(v, t)
            lateral, prev_lane = v.lateral, v.prev_lane
            self._update_lateral(v, dt)
            x, y, h = self._pose(v)
            if v.lateral != lateral and self._side_blocked(v, x, y, h):
                # Sliding over would touch someone beside it: give the lane change up.
                v.lateral, v.prev_lane = lateral, prev_lane
                self._abort_lane_change(v)
                x, y, h = self._pose(v)
            v.set_pose(x, y, h)
            v.lane_index = self.info[v.lane_uid].index
            v.lane = self.town.lanes[v.lane_uid]

    def undo_step(self, v: BackgroundVehicle) -> None:
        """Put a vehicle back where it was before this step, stopped (it drove into the ego)."""
        before = self._before.get(v.actor_id)
        if before is None:
            return
        v.lane_uid, v.s, v.lateral, v.prev_lane, v.lane_change_undo, (x, y, h) = before
        v.set_pose(x, y, h)
        v.lane_index = self.info[v.lane_uid].index
        v.lane = self.town.lanes[v.lane_uid]
        v.speed = 0.0

    def _abort_lane_change(self, v: BackgroundVehicle) -> None:
        """Back to the lane a vehicle was leaving (it steers back in; it may try again later)."""
        undo = v.lane_change_undo
        if undo is None or v.prev_lane != undo[0] or v.lane_uid != undo[1]:
            return  # already past the lane it left: nothing to go back to
        old, target, shift, connector = undo
        v.s = self._s_across(v.s, target, old)
        v.lane_uid = old
        v.lateral -= shift
        v.lateral_target = 0.0
        v.prev_lane = target  # it still overlaps the target lane until it is back
        v.next_connector = connector
        v.lane_change_undo = None
        v.lane_change_cooldown = self.config.lane_change_cooldown

    def _s_across(self, s: float, lane: int, target: int) -> float:
        """``s`` on ``lane`` carried over to the parallel ``target`` (same fraction of its length)."""
        length = self.table.length
        return s * length[target] / max(length[lane], 1e-6)

    def _pose(self, v: BackgroundVehicle) -> tuple[float, float, float]:
        """World pose of a vehicle from its lane coordinates (yawed while changing lanes)."""
        x, y, h = self.table.pose(v.lane_uid, v.s, v.lateral)
        if v.lateral != v.lateral_target and v.speed > self.config.lane_change_yaw_speed:
            h += math.atan2(math.copysign(1.0, v.lateral_target - v.lateral), v.speed)
        return x, y, h

    def _side_blocked(self, v: BackgroundVehicle, x: float, y: float, h: float) -> bool:
        """Whether a vehicle at this pose would overlap the ego or another vehicle."""
        me = Footprint(x, y, h, v.half_length, 0.5 * v.WIDTH)
        reach = v.diagonal
        ego = self.world.ego
        others = [ego] if ego is not None else []
        others += [u for u in self.vehicles if u is not v]
        for u in others:
            if abs(u.position[0] - x) > reach + 0.5 * u.diagonal:
                continue
            if abs(u.position[1] - y) > reach + 0.5 * u.diagonal:
                continue
            if penetration(me, footprint(u)).depth > 0.0:
                return True
        return False

    def _update_lateral(self, v: BackgroundVehicle, dt: float) -> None:
        if v.lateral == v.lateral_target:
            return
        # Lateral speed up to 1 m/s (a lane change takes about 3.5 s), gentler when slow so the
        # yaw offset atan(v_lat / v) stays small.
        c = self.config
        step = (
            min(c.lateral_speed_max, max(c.lateral_speed_min, c.lateral_speed_gain * v.speed)) * dt
        )
        d = v.lateral_target - v.lateral
        if abs(d) <= step:
            v.lateral = v.lateral_target
            v.prev_lane = None
        else:
            v.lateral += math.copysign(step, d)
            if (
                abs(v.lateral - v.lateral_target)
                < 0.5 * self.table.width[v.lane_uid] - 0.5 * v.WIDTH
            ):
                v.prev_lane = None  # fully in the new lane

    def _advance_lanes(self, v: BackgroundVehicle, t: float) -> None:
        length = self.table.length
        while v.s > length[v.lane_uid]:
            cur = v.lane_uid
            info = self.info[cur]
            if info.ends_at is not None:
                nxt = v.next_connector
                if nxt is None or nxt not in info.successors:
                    nxt = info.successors[int(self.world.rng.integers(len(info.successors)))]
                    v.next_connector = nxt
                j, arm = info.ends_at
                junction = self.town.junctions[j]
                if junction.control == "signal" and self.world.signals.state(j, arm, t) == RED:
                    if v.ignores_rules:
                        self.scripted_red_light_runs += 1
                    else:
                        self.red_light_runs += 1
                v.junction_entry_time = t
            elif info.successors:
                nxt = info.successors[0]
            else:
                v.s = length[cur]
                v.speed = 0.0
                return
            v.s -= length[cur]
            v.lane_uid = nxt
            v.lane_change_undo = None
            if v.prev_lane is not None and info.kind == "road" and info.ends_at is None:
                # Mid lane change onto the next piece of the road: it still straddles the piece
                # that continues the lane it is leaving.
                old = self.info[v.prev_lane].successors
                v.prev_lane = old[0] if len(old) == 1 else None
            else:
                v.prev_lane = None
            if info.kind == "connector":
                v.ignores_rules = (
                    False  # a scenario's rule breaker is back to normal after its junction
                )
                v.junction_entry_time = None
                v.stop_served_at = None
                v.stopped_since = None
                v.yellow_choice = None
                v.next_connector = self._choose_connector(nxt)

    # ---------------------------------------------------------------------- decisions
    def _idm(
        self,
        v: float,
        v0: float,
        gap: float,
        v_lead: float,
        s0: float,
        headway: float | None = None,
    ) -> float:
        """IDM acceleration for a bumper gap ``gap`` to a leader moving at ``v_lead``."""
        free = 1.0 - (v / v0) ** self.IDM_DELTA if v0 > self.config.min_desired_speed else -1.0
        if gap <= CONTACT_GAP:
            return -BackgroundVehicle.MAX_DECEL
        T = self.IDM_T if headway is None else headway
        s_star = s0 + max(0.0, v * T + v * (v - v_lead) / self._sqrt_ab)
        return self.IDM_A * (free - (s_star / gap) ** 2)

    def _decide(self, v: BackgroundVehicle, t: float, dt: float) -> float:
        speed = v.speed
        if (
            v.ignores_rules
            and speed < RUNNER_GIVE_UP_SPEED
            and self.info[v.lane_uid].kind == "road"
        ):
            # A scenario's rule breaker held up before its junction (a pedestrian, a queue) has
            # lost its timing: from here on it is an ordinary driver and obeys its light.
            v.ignores_rules = False
        # A scenario's rule breaker also ignores speed limits and curve speeds (it is timed to
        # meet the ego; see pcsg_bench.envs.scenarios.junction_runner).
        reckless = v.ignores_rules
        v0 = v.target_speed if reckless else min(v.target_speed, self.lane_vmax[v.lane_uid])
        c = self.config
        lookahead = max(c.lookahead_min, speed * c.lookahead_time + c.lookahead_base)
        lanes, offsets, blocked = self._path(v, lookahead)
        front = v.s + v.half_length
        a = (
            self.IDM_A * (1.0 - (speed / v0) ** self.IDM_DELTA)
            if v0 > c.min_desired_speed
            else -self.IDM_B
        )
        # Curves ahead: reach the lower limit by the start of the lane.
        for lane, off in zip(lanes[1:], offsets[1:], strict=True):
            vmax = self.lane_vmax[lane]
            if speed > vmax and not reckless:
                d = max(off - front, MIN_BRAKING_DISTANCE)
                a = min(a, (vmax * vmax - speed * speed) / (2.0 * d))
        # Leader on the path (and, while changing lanes, in the lane being left).
        gap, v_lead = self._leader(v, lanes, offsets, front, lookahead)
        if gap < INF:
            a = min(a, self._idm(speed, v0, gap, v_lead, v.JAM_GAP))
        if v.prev_lane is not None:
            old_gap, old_v = self._leader_in_lane(v, v.prev_lane, front)
            if old_gap < INF:
                a = min(a, self._idm(speed, v0, old_gap, old_v, v.JAM_GAP))
        # Junction: stop lines and yielding.
        stop = self._junction_stop(v, lanes, offsets, front, t, blocked)
        if stop < INF:
            # A shorter headway to a fixed stop point: stop crisply instead of creeping up to it.
            gap_to_stop = stop - front - v.STOP_GAP + CONTACT_GAP
            a = min(a, self._idm(speed, v0, gap_to_stop, 0.0, CONTACT_GAP, headway=c.stop_headway))
        # Lane changes (decided here, executed immediately; the lateral motion follows).
        static = self._static_gap(lanes, offsets, front)
        self._track_static_wait(v, static, gap, t)
        self._lane_change(v, lanes, offsets, gap, v_lead, t, dt, static)
        return max(a, -BackgroundVehicle.MAX_DECEL)

    def _static_gap(self, lanes: list[int], offsets: list[float], front: float) -> float:
        """Gap from a front to the first static obstacle ahead on the path (INF: none in range)."""
        reach = self.config.static_pass_range
        for lane, off in zip(lanes, offsets, strict=True):
            if off - front > reach:
                break
            for e in self.static_entries.get(lane, ()):
                gap = off + e.rear - front
                if gap > -AHEAD_TOLERANCE:
                    return gap if gap <= reach else INF
        return INF

    def _track_static_wait(self, v: BackgroundVehicle, static: float, gap: float, t: float) -> None:
        """Time a vehicle has stood with a static obstacle as its leader (for the patience rule)."""
        c = self.config
        if (
            v.speed < c.static_wait_speed
            and static < INF
            and gap >= static - LEADER_MATCH
            and static < c.static_wait_gap
        ):
            if v.static_wait_since is None:
                v.static_wait_since = t
            self.max_static_wait = max(self.max_static_wait, t - v.static_wait_since)
        else:
            v.static_wait_since = None

    def _leader(
        self,
        v: BackgroundVehicle,
        lanes: list[int],
        offsets: list[float],
        front: float,
        lookahead: float,
    ) -> tuple[float, float]:
        buckets = self.buckets
        center = v.s
        found = (INF, 0.0)
        for lane, off in zip(lanes, offsets, strict=True):
            if off - front > lookahead:
                break
            for e in buckets.get(lane, ()):
                if e.actor is v or (v.ignores_rules and e.actor is self.world.ego):
                    continue
                rear = off + e.rear
                if rear >= front - CONTACT_GAP:
                    found = (rear - front, e.speed)
                    break
                if off + e.front > center and lane == v.lane_uid and off == 0.0:
                    # Overlapping from ahead (a merge or a crash): brake.
                    return CONTACT_GAP, 0.0
            if found[0] < INF:
                break
        # Diverging connectors share their first metres: whoever is there is a leader too.
        div = self._diverge_leader(v, lanes, offsets, front)
        return div if div[0] < found[0] else found

    def _leader_in_lane(self, v: BackgroundVehicle, lane: int, front: float) -> tuple[float, float]:
        """First road user ahead in one lane (same longitudinal coordinate as the vehicle's)."""
        for e in self.buckets.get(lane, ()):
            if e.actor is not v and e.rear >= front - CONTACT_GAP:
                return e.rear - front, e.speed
        return INF, 0.0

    def _diverge_leader(
        self, v: BackgroundVehicle, lanes: list[int], offsets: list[float], front: float
    ) -> tuple[float, float]:
        """Leaders on connectors sharing this path's first or last metres.

        Diverging connectors coincide at their start: a road user there is ahead by its own ``s``.
        Merging connectors coincide at their end: one closer to the shared exit is ahead, by the
        difference of the remaining distances (the usual virtual-leader treatment of merges).
        """
        best = (INF, 0.0)
        length = self.table.length
        for lane, off in zip(lanes, offsets, strict=True):
            info = self.info[lane]
            if info.kind != "connector":
                continue
            junction = self.town.junctions[info.junction]
            for z in junction.conflicts.get(lane, ()):
                if z.kind == "diverge":
                    for e in self.buckets.get(z.other, ()):
                        if e.actor is v or e.rear > z.other_end:
                            continue
                        gap = off + e.rear - front
                        if -AHEAD_TOLERANCE < gap < best[0]:
                            best = (max(gap, CONTACT_GAP), e.speed)
                elif z.kind == "merge":
                    shift = length[lane] - length[z.other]  # other-connector s -> this path's s
                    for e in self.buckets.get(z.other, ()):
                        if e.actor is v or e.front < z.other_start - self.config.merge_reach:
                            continue
                        gap = off + shift + e.rear - front
                        if -AHEAD_TOLERANCE < gap < best[0]:
                            best = (max(gap, CONTACT_GAP), e.speed)
            break
        return best

    # --------------------------------------------------------------------- junctions
    def _junction_participants(self) -> dict[int, list[_Participant]]:
        """Per junction: ``(actor, connector, inside, d)`` of the road users that matter for yielding.

        Inside a junction ``d`` is the actor's ``s`` on its connector. On an approach only the
        first road user of each lane counts (``d`` = its front's distance to the stop line; the
        ones queued behind it cannot arrive first); the ego's movement is unknown, so it appears
        once per connector it could take.
        """
        parts: dict[int, list[_Participant]] = {}
        first: dict[int, tuple[float, JunctionUser, list[int]]] = {}
        info = self.info
        length = self.table.length
        reach = self.config.junction_range
        for v in self.vehicles:
            li = info[v.lane_uid]
            if li.kind == "connector":
                parts.setdefault(li.junction, []).append(_Participant(v, v.lane_uid, True, v.s))
            elif li.ends_at is not None:
                d = length[v.lane_uid] - v.s - v.half_length
                if d < reach and (v.lane_uid not in first or d < first[v.lane_uid][0]):
                    c = v.next_connector if v.next_connector in li.successors else -1
                    first[v.lane_uid] = (d, v, [c])
        ego = self.world.ego
        if ego is not None:
            for hit in self.world.ego_lane_hits:
                hi = info[hit.lane]
                if abs(hit.lateral) > self.table.width[hit.lane] / 2 + EGO_APPROACH_MARGIN:
                    continue
                dh = abs((ego.heading - hit.heading + math.pi) % (2 * math.pi) - math.pi)
                if dh > EGO_APPROACH_HEADING:
                    continue
                if hi.kind == "connector":
                    parts.setdefault(hi.junction, []).append(
                        _Participant(ego, hit.lane, True, hit.s)
                    )
                elif hi.ends_at is not None:
                    d = length[hit.lane] - hit.s - 0.5 * ego.LENGTH
                    if d < reach and (hit.lane not in first or d < first[hit.lane][0]):
                        first[hit.lane] = (d, ego, list(hi.successors))
        for lane, (d, actor, conns) in first.items():
            j = info[lane].ends_at[0]
            for c in conns:
                parts.setdefault(j, []).append(_Participant(actor, c, False, d))
        return parts

    def _junction_stop(
        self,
        v: BackgroundVehicle,
        lanes: list[int],
        offsets: list[float],
        front: float,
        t: float,
        blocked: bool,
    ) -> float:
        """Path coordinate where the vehicle's front must stop (INF if it may go on)."""
        if v.ignores_rules:
            return INF
        info = self.info
        li = info[v.lane_uid]
        if li.kind == "connector":
            return self._inside_yield(v, li.junction, v.lane_uid, 0.0, front, t)
        # Approaching: find the next stop line on the path.
        for k, lane in enumerate(lanes):
            ends = info[lane].ends_at
            if ends is None:
                continue
            line = offsets[k] + self.table.length[lane]
            if line - front > self.config.junction_range:
                return INF
            if blocked and k == len(lanes) - 1:
                self._maybe_replan(v, lane, line - front)
                return line
            conn = lanes[k + 1] if k + 1 < len(lanes) else None
            if conn is None:
                return line
            j, arm = ends
            dist = line - front
            # Committed: too close (or too fast) to stop before the line any more. Stopping there
            # would leave the car on the crosswalk; it enters and only yields to occupied zones.
            committed = dist < 0.0 or v.speed * v.speed > 2.0 * self.config.commit_decel * dist
            if not committed and self._must_stop_at_line(v, j, arm, conn, dist, t, k == 0):
                return line
            inside = self._inside_yield(v, j, conn, line, front, t, approaching=True)
            if inside < INF:
                return inside
            return INF
        return INF

    def _maybe_replan(self, v: BackgroundVehicle, lane: int, dist: float) -> None:
        """Give up a lane change that can no longer happen: take a movement from this lane."""
        c = self.config
        if dist < c.replan_distance and v.speed < c.replan_speed and lane == v.lane_uid:
            succ = self.info[lane].successors
            if succ:
                v.next_connector = succ[int(self.world.rng.integers(len(succ)))]

    def _must_stop_at_line(
        self,
        v: BackgroundVehicle,
        j: int,
        arm: str,
        conn: int,
        dist: float,
        t: float,
        on_last_lane: bool,
    ) -> bool:
        junction = self.town.junctions[j]
        control = junction.control
        c = self.config
        speed = v.speed
        if control == "signal":
            state = self.world.signals.state(j, arm, t)
            if state == RED:
                return True
            if state == YELLOW:
                cyc = self.world.signals.cycle_index(j, t)
                if v.yellow_choice is None or v.yellow_choice[:2] != (j, cyc):
                    need = speed * speed / (2.0 * max(dist, MIN_STOP_DISTANCE))
                    can_stop = dist > 0 and need <= c.yellow_decel
                    v.yellow_choice = (j, cyc, not can_stop)
                if not v.yellow_choice[2]:
                    return True
        stop_sign = junction.arms[arm].stop_controlled
        if stop_sign and on_last_lane:
            if v.stop_served_at is None:
                if (
                    v.stopped_since is not None
                    and dist < c.stop_line_reach
                    and t - v.stopped_since >= c.stop_hold
                ):
                    v.stop_served_at = t
                else:
                    return True
        elif stop_sign:
            return True
        if on_last_lane and not self._exit_has_room(v, conn):
            return True
        if dist > c.yield_range and control != "signal":
            return False  # yielding decisions are made near the line
        return self._must_yield(v, junction, arm, conn, dist, t)

    def _exit_has_room(self, v: BackgroundVehicle, conn: int) -> bool:
        exit_lane = self.info[conn].successors[0]
        c = self.config
        need = v.LENGTH + v.JAM_GAP + c.exit_margin
        for e in self.buckets.get(exit_lane, ()):
            if e.actor is v:
                continue
            return e.rear >= need or e.speed > c.exit_moving_speed
        # Vehicles still on the same connector ahead also occupy the exit.
        queue = c.exit_queue_speed
        for e in self.buckets.get(conn, ()):
            if e.actor is not v and e.speed < queue and e.rear > self.table.length[conn] - need:
                return False
        return True

    def _conflict(self, c1: int, c2: int, junction) -> Conflict | None:
        for z in junction.conflicts.get(c1, ()):
            if z.other == c2:
                return z
        return None

    def _priority(self, junction, arm_v: str, move_v: str, arm_u: str, move_u: str) -> bool:
        """Whether a vehicle from ``arm_u`` has right of way over one from ``arm_v``."""
        control = junction.control
        oncoming = arm_u == OPPOSITE[arm_v]
        if control == "signal":
            return oncoming and move_v == "left" and move_u != "left"
        if control in ("two_way_stop", "priority"):
            major_v, major_u = junction.arms[arm_v].major, junction.arms[arm_u].major
            if major_u != major_v:
                return major_u
            if oncoming:
                return move_v == "left" and move_u != "left"
            return arm_u == CCW_NEXT[arm_v]  # same class: yield to the right
        if control == "priority_right":
            if oncoming:
                return move_v == "left" and move_u != "left"
            return arm_u == CCW_NEXT[arm_v]
        return False  # all-way stop: order of arrival, handled separately

    def _must_yield(
        self, v: BackgroundVehicle, junction, arm: str, conn: int, dist: float, t: float
    ) -> bool:
        """Gap acceptance before entering the junction."""
        info = self.info
        c = self.config
        move_v = info[conn].movement
        speed = max(v.speed, 0.0)
        v_eff = max(0.5 * (speed + min(v.target_speed, self.lane_vmax[conn])), c.yield_min_speed)
        for u, cu, inside, du in self._participants.get(junction.id, ()):
            if u is v or cu < 0:
                continue
            z = self._conflict(conn, cu, junction)
            if z is None or z.kind == "diverge":
                continue
            u_len = u.LENGTH
            if inside:
                if du - 0.5 * u_len < z.other_end:  # has not cleared the zone
                    return True
                continue
            arm_u = info[cu].from_arm
            if arm_u == arm:
                continue  # same approach: car following handles it
            u_speed = max(u.speed, 0.0)
            if junction.control == "all_way_stop":
                if self._served_before(u, v):
                    return True
                continue
            if not self._priority(junction, arm, move_v, arm_u, info[cu].movement):
                continue
            if self._will_stop(u, junction, arm_u, du, t):
                continue
            if self._waited_longer(v, dist, u, du, u_speed):
                continue
            eta_u = (
                (du + z.other_start) / max(u_speed, c.eta_min_speed)
                if u_speed > c.creep_speed
                else (du + z.other_start) / c.start_speed + c.start_delay
            )
            t_clear = (max(dist, 0.0) + z.end + v.LENGTH) / v_eff
            if eta_u < t_clear + c.gap_margin:
                return True
        return False

    @staticmethod
    def _served_before(u: JunctionUser, v: BackgroundVehicle) -> bool:
        """All-way stop order: ``u`` served its stop sign before ``v`` (ties broken by id)."""
        served_u = u.stop_served_at
        served_v = v.stop_served_at
        return served_u is not None and (
            served_v is None
            or served_u < served_v
            or (served_u == served_v and u.actor_id < v.actor_id)
        )

    def _waited_longer(
        self, v: BackgroundVehicle, dist: float, u: JunctionUser, du: float, u_speed: float
    ) -> bool:
        """Deadlock breaker: among vehicles standing at their lines, the longest waiting goes.

        A total order on (standing since, id), so exactly one of them goes first.
        """
        c = self.config
        if not (
            u_speed < c.creep_speed
            and du < c.waiting_distance
            and v.speed < c.creep_speed
            and dist < c.waiting_distance
        ):
            return False
        wait_u = u.stopped_since
        wait_v = v.stopped_since
        return (
            wait_v is not None
            and wait_u is not None
            and (wait_v, v.actor_id) < (wait_u, u.actor_id)
        )

    def _will_stop(self, u: JunctionUser, junction, arm_u: str, du: float, t: float) -> bool:
        """Whether an approaching road user is bound to stop at its line (red, unserved stop sign)."""
        if junction.control == "signal":
            state = self.world.signals.state(junction.id, arm_u, t)
            if state == RED:
                return True
            if state == YELLOW and isinstance(u, BackgroundVehicle) and u.yellow_choice is not None:
                return not u.yellow_choice[2]
            return False
        if junction.arms[arm_u].stop_controlled:
            return u.stop_served_at is None
        return False

    def _inside_yield(
        self,
        v: BackgroundVehicle,
        j: int,
        conn: int,
        off: float,
        front: float,
        t: float,
        approaching: bool = False,
    ) -> float:
        """Stop point before a conflict zone occupied by (or promised to) another vehicle."""
        junction = self.town.junctions[j]
        c = self.config
        s_front = front - off  # the vehicle's front in the connector's coordinate
        entered = v.junction_entry_time if not approaching else INF
        best = INF
        for u, cu, inside, du in self._participants.get(j, ()):
            if u is v or cu < 0 or not inside:
                continue
            z = self._conflict(conn, cu, junction)
            if z is None or z.kind == "diverge":
                continue
            if s_front > z.start + ZONE_TOLERANCE:
                continue  # already in the zone: clear it
            u_rear = du - 0.5 * u.LENGTH
            if u_rear >= z.other_end:
                continue  # it has cleared the zone
            u_front = du + 0.5 * u.LENGTH
            in_zone = u_front > z.other_start
            u_entered = u.junction_entry_time
            # Entry order (time, id) is a strict total order: simultaneous entries still rank.
            earlier = u_entered is not None and (u_entered, u.actor_id) < (entered, v.actor_id)
            if u is self.world.ego:
                if not in_zone and u.speed < c.creep_speed:
                    continue  # a standing ego outside the zone is letting us through
                earlier = True  # the ego is not part of the reservation order: never cut it off
            if not (in_zone or earlier):
                continue
            if not in_zone:
                u_speed = max(u.speed, c.inside_eta_min_speed)
                eta_u = (z.other_start - u_front) / u_speed
                v_eff = max(v.speed, c.yield_min_speed)
                t_clear = (z.end - s_front + v.LENGTH) / v_eff
                if eta_u > t_clear + c.gap_margin:
                    continue
            best = min(best, off + z.start)
        return best

    # -------------------------------------------------------------------- lane changes
    def _lane_change(
        self,
        v: BackgroundVehicle,
        lanes: list[int],
        offsets: list[float],
        gap: float,
        v_lead: float,
        t: float,
        dt: float,
        static: float = INF,
    ) -> None:
        """Decide on a lane change and start it (the lateral motion follows in later steps)."""
        if v.lane_change_cooldown > 0:
            v.lane_change_cooldown -= dt
            return
        li = self.info[v.lane_uid]
        if li.kind != "road" or v.prev_lane is not None:
            return
        blocked = static < INF and gap >= static - LEADER_MATCH
        if v.kind == ActorKind.CYCLIST and not blocked:
            return  # cyclists keep their lane, except to get round a static obstacle
        if (
            li.starts_at is not None
            and v.s < self.config.lane_change_after_junction + v.half_length
        ):
            return  # no lane changes while leaving a junction (others are still merging in)
        target = self._lane_change_target(v, li, gap, v_lead, static, blocked)
        if target is None or not self._gap_ok(target, v):
            return
        self._start_lane_change(v, li, target)

    def _lane_change_target(
        self, v: BackgroundVehicle, li, gap: float, v_lead: float, static: float, blocked: bool
    ) -> int | None:
        """The neighbour lane a vehicle wants to move to, if any (before gap acceptance)."""
        cfg = self.config
        remaining = self.table.length[v.lane_uid] - v.s
        chain = self.town.roads[li.road].lanes[li.direction][li.lane_pos]
        remaining_road = remaining + sum(
            self.table.length[u] for u in chain[chain.index(v.lane_uid) + 1 :]
        )
        # Mandatory: the planned connector leaves from another lane position.
        c = v.next_connector
        if (
            c is not None
            and self.info[c].lane_pos != li.lane_pos
            and remaining_road > cfg.mandatory_change_room + cfg.mandatory_change_time * v.speed
        ):
            return li.left if self.info[c].lane_pos < li.lane_pos else li.right
        # A static obstacle is the leader: move to a free neighbour lane, even from a standstill
        # right behind it (it will never move; CARLA's S1 traffic goes around too).
        if blocked and remaining_road > cfg.static_change_room:
            return self._better_side(li, v, static)
        # Discretionary: pass a blocked lane (cyclist, stopped vehicle) far from a junction.
        if (
            cfg.pass_gap_min + v.speed < gap < cfg.pass_gap_max
            and v_lead < cfg.pass_speed_ratio * v.target_speed
            and remaining_road > cfg.pass_room
        ):
            return self._better_side(li, v, gap)
        return None

    def _better_side(self, li, v: BackgroundVehicle, gap_here: float) -> int | None:
        """The first neighbour lane (left, then right) better than a gap of ``gap_here``."""
        for side in (li.left, li.right):
            if side is not None and self._lane_is_better(side, v, gap_here):
                return side
        return None

    def _start_lane_change(self, v: BackgroundVehicle, li, target: int) -> None:
        """Move a vehicle's lane coordinates to ``target``, keeping its world position."""
        c = v.next_connector
        lat_sign = 1.0 if target == li.right else -1.0  # the old lane lies to the target's left
        s_new = self._s_across(v.s, v.lane_uid, target)
        v.lane_change_undo = (v.lane_uid, target, lat_sign * self.table.width[target], c)
        v.prev_lane = v.lane_uid
        v.lane_uid = target
        v.s = s_new
        v.lateral = lat_sign * self.table.width[target] + v.lateral
        v.lateral_target = 0.0
        v.lane_change_cooldown = self.config.lane_change_cooldown
        if self._upcoming_arm(target) is not None and (
            c is None or self.info[c].lane_pos != self.info[target].lane_pos
        ):
            v.next_connector = (
                self._choose_connector(target) if c is None else self._same_move(target, c)
            )

    def _same_move(self, lane: int, connector: int) -> int:
        """The connector of the same movement from ``lane``'s position, or the original one."""
        info = self.info
        move, frm, to = info[connector].movement, info[connector].from_arm, info[connector].to_arm
        end = self._upcoming_arm(lane)
        if end is None:
            return connector
        junction = self.town.junctions[end[0]]
        for k in junction.connectors:
            if (
                info[k].from_arm == frm
                and info[k].to_arm == to
                and info[k].movement == move
                and info[k].lane_pos == info[lane].lane_pos
            ):
                return k
        return connector

    def _lane_is_better(self, lane: int, v: BackgroundVehicle, gap_here: float) -> bool:
        for e in self.buckets.get(lane, ()):
            if e.rear > v.s:
                c = self.config
                return e.rear - v.s > gap_here + c.better_gap or e.speed > v.speed + c.better_speed
        return True

    def _gap_ok(self, lane: int, v: BackgroundVehicle) -> bool:
        """Gap acceptance in the target lane (and the lanes feeding it, for followers)."""
        c = self.config
        s = self._s_across(v.s, v.lane_uid, lane)
        entries = [(e, 0.0) for e in self.buckets.get(lane, ())]
        for pred in self.info[lane].predecessors:
            off = -self.table.length[pred]
            entries += [(e, off) for e in self.buckets.get(pred, ())]
        for e, off in entries:
            if e.actor is v:
                continue
            ahead = off + e.rear - (s + v.half_length)
            behind = (s - v.half_length) - (off + e.front)
            if ahead >= 0:
                if ahead < c.merge_gap + max(0.0, v.speed - e.speed) * c.merge_ahead_time:
                    return False
            elif behind >= 0:
                closing = max(0.0, e.speed - v.speed) * c.merge_behind_time
                if behind < c.merge_gap + closing + e.speed * c.merge_follower_headway:
                    return False
            else:
                return False
        return True

    # ---------------------------------------------------------------- spawn / despawn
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
        lst.append(_Entry(v.s - v.half_length, v.s + v.half_length, v.speed, v))
        lst.sort(key=lambda e: e.rear)
