"""The traffic manager: the background vehicles of a world, their buckets, paths, car following
and one step; junction rules, lane changes and spawning are its mixins
(:mod:`.junction_rules`, :mod:`.lane_changes`, :mod:`.spawning`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.envs.actors.base import BackgroundVehicle, RoadUser
from pcsg_bench.envs.actors.traffic.buckets import INF, LEADER_MATCH, Entry
from pcsg_bench.envs.actors.traffic.junction_rules import JunctionRules
from pcsg_bench.envs.actors.traffic.lane_changes import LaneChanges
from pcsg_bench.envs.actors.traffic.spawning import Spawning
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.road.signals import RED

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["TrafficManager"]

RUNNER_GIVE_UP_SPEED = 1.0  # [m/s] a scenario runner slowed below this before its junction quits
PEDESTRIAN_EXTENT = 0.4  # [m] half the stretch of lane a pedestrian on the road blocks
CONTACT_GAP = 0.05  # [m] a bumper gap this small is a contact: the IDM brakes at its maximum
AHEAD_TOLERANCE = 0.5  # [m] a road user reaching this far behind a front still counts as ahead
MIN_BRAKING_DISTANCE = 0.5  # [m] curve speeds are reached over at least this distance
MAX_PATH_LANES = 10  # lanes planned ahead at most
IMPLAUSIBLE_ACCEL = 10  # [m/s2] a speed gain above this in one step is counted as an anomaly


class TrafficManager(Spawning, JunctionRules, LaneChanges):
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
        self.buckets: dict[int, list[Entry]] = {}
        # Each vehicle's lane state and pose at the start of the step (undo_step).
        self._before: dict[int, tuple] = {}
        self.static_entries: dict[int, list[Entry]] = {}
        self.lane_vmax = [self._lane_vmax(u) for u in range(len(self.info))]
        self._sqrt_ab = 2.0 * math.sqrt(self.IDM_A * self.IDM_B)
        self._road_samples = np.flatnonzero(
            np.isin(self.table.glane, np.asarray(self.town.road_lanes(), dtype=np.int64))
        )
        self._spawn_budget_t = -INF
        self._target = 0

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
                Entry(s - extent, s + extent, 0.0, actor)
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

    def _build_buckets(self) -> None:
        buckets: dict[int, list[Entry]] = {k: list(v) for k, v in self.static_entries.items()}
        for v in self.vehicles:
            hl = v.half_length
            buckets.setdefault(v.lane_uid, []).append(Entry(v.s - hl, v.s + hl, v.speed, v))
            if v.prev_lane is not None:
                buckets.setdefault(v.prev_lane, []).append(Entry(v.s - hl, v.s + hl, v.speed, v))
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
                    Entry(hit.s - ext, hit.s + ext, ego.speed * math.cos(dh), ego)
                )
        for ped, lane, s in world.pedestrians.on_road_entries():
            buckets.setdefault(lane, []).append(
                Entry(s - PEDESTRIAN_EXTENT, s + PEDESTRIAN_EXTENT, 0.0, ped)
            )
        for lst in buckets.values():
            lst.sort(key=lambda e: e.rear)
        self.buckets = buckets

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
            if v.constant_speed:
                v.act({"acceleration": 0.0})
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

    def _pose(self, v: BackgroundVehicle) -> tuple[float, float, float]:
        """World pose of a vehicle from its lane coordinates (yawed while changing lanes)."""
        x, y, h = self.table.pose(v.lane_uid, v.s, v.lateral)
        if v.lateral != v.lateral_target and v.speed > self.config.lane_change_yaw_speed:
            h += math.atan2(math.copysign(1.0, v.lateral_target - v.lateral), v.speed)
        return x, y, h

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
        # A scenario's rule breaker is blind to the ego here too, as on its own path.
        ignored = (v, self.world.ego) if v.ignores_rules else (v,)
        for lane, off in zip(lanes, offsets, strict=True):
            info = self.info[lane]
            if info.kind != "connector":
                continue
            junction = self.town.junctions[info.junction]
            for z in junction.conflicts.get(lane, ()):
                if z.kind == "diverge":
                    for e in self.buckets.get(z.other, ()):
                        if any(e.actor is a for a in ignored) or e.rear > z.other_end:
                            continue
                        gap = off + e.rear - front
                        if -AHEAD_TOLERANCE < gap < best[0]:
                            best = (max(gap, CONTACT_GAP), e.speed)
                elif z.kind == "merge":
                    shift = length[lane] - length[z.other]  # other-connector s -> this path's s
                    for e in self.buckets.get(z.other, ()):
                        if (
                            any(e.actor is a for a in ignored)
                            or e.front < z.other_start - self.config.merge_reach
                        ):
                            continue
                        gap = off + shift + e.rear - front
                        if -AHEAD_TOLERANCE < gap < best[0]:
                            best = (max(gap, CONTACT_GAP), e.speed)
            break
        return best
