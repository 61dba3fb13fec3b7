"""Lane changes of the background traffic: for the next turn, round obstacles and slow leaders,
with gap acceptance; the lateral motion and its abort."""

from __future__ import annotations

import math

from pcsg_bench.envs.actors.base import ActorKind, BackgroundVehicle
from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.actors.traffic.buckets import INF, LEADER_MATCH

__all__ = ["LaneChanges"]


class LaneChanges:
    """Lane changes of the background traffic: for the next turn, round obstacles and slow leaders, A mixin of :class:`~.manager.TrafficManager` (it reads the
    manager's world, config, lane tables and buckets)."""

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
