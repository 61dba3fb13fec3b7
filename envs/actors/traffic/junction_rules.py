"""Junction rules of the background traffic: stop lines, signals, stop signs, right of way,
yielding inside the junction and "don't block the box"."""

from __future__ import annotations

import math
from typing import NamedTuple

from pcsg_bench.envs.actors.base import BackgroundVehicle, JunctionUser
from pcsg_bench.envs.actors.traffic.buckets import INF
from pcsg_bench.envs.road.signals import RED, YELLOW
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE, Conflict

__all__ = ["JunctionRules"]

ZONE_TOLERANCE = 0.3  # [m] a front this far into a conflict zone is in it (it clears the zone)
MIN_STOP_DISTANCE = 0.1  # [m] the yellow-light deceleration is computed over at least this
# The ego takes part in a junction's rules from a lane it is within this of the edge of, heading
# within this angle of it.
EGO_APPROACH_MARGIN = 0.5
EGO_APPROACH_HEADING = math.radians(50)


class Participant(NamedTuple):
    """A road user that matters for yielding at one junction (see ``JunctionRules._junction_participants``)."""

    actor: JunctionUser
    connector: int  # the connector it is on or may take (-1: unknown)
    inside: bool  # on the connector (else on the approach)
    d: float  # inside: its s on the connector; approaching: its front's distance to the line [m]


class JunctionRules:
    """Junction rules of the background traffic: stop lines, signals, stop signs, right of way, A mixin of :class:`~.manager.TrafficManager` (it reads the
    manager's world, config, lane tables and buckets)."""

    def _junction_participants(self) -> dict[int, list[Participant]]:
        """Per junction: ``(actor, connector, inside, d)`` of the road users that matter for yielding.

        Inside a junction ``d`` is the actor's ``s`` on its connector. On an approach only the
        first road user of each lane counts (``d`` = its front's distance to the stop line; the
        ones queued behind it cannot arrive first); the ego's movement is unknown, so it appears
        once per connector it could take.
        """
        parts: dict[int, list[Participant]] = {}
        first: dict[int, tuple[float, JunctionUser, list[int]]] = {}
        info = self.info
        length = self.table.length
        reach = self.config.junction_range
        for v in self.vehicles:
            li = info[v.lane_uid]
            if li.kind == "connector":
                parts.setdefault(li.junction, []).append(Participant(v, v.lane_uid, True, v.s))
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
                        Participant(ego, hit.lane, True, hit.s)
                    )
                elif hi.ends_at is not None:
                    d = length[hit.lane] - hit.s - 0.5 * ego.LENGTH
                    if d < reach and (hit.lane not in first or d < first[hit.lane][0]):
                        first[hit.lane] = (d, ego, list(hi.successors))
        for lane, (d, actor, conns) in first.items():
            j = info[lane].ends_at[0]
            for c in conns:
                parts.setdefault(j, []).append(Participant(actor, c, False, d))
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
