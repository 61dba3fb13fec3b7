"""Route criteria: the CARLA leaderboard 1.0 monitors, evaluated every env step.

Implements, with LB1.0's constants (``docs/metrics.md``):

* **Route completion**: the index into the 1 m dense route advances to the furthest of the next
  ``RC_WINDOW`` points that the ego has passed (``dot(p - wp, forward(wp)) > 0``); RC = driven
  route metres / route length. Success when RC > 99 % and the ego is within 10 m of the goal; RC
  is then 100 %.
* **Collisions** by type (pedestrian; vehicle, cyclists included; layout/static), ignoring a new
  collision within 3 m of a registered one (forgotten once the ego is > 5 m away) and the same
  actor within 5 s.
* **Red light**: the ego's rear segment (−0.8·half-length to −(half-length + 1) m behind the
  centre, swept over the step) crosses the *entry line* of a junction arm while its light is red,
  heading into the junction; each light counts once in a row. The entry line is the stop line
  extended over the whole width of the arm, sidewalks included (:class:`Approach`): a car cannot
  run a light by driving at the curb, on the sidewalk or in the oncoming lane.
* **Stop sign**: the ego's centre crossed the inner edge of a stop-controlled approach's *zone*
  (the last ``stop_zone`` metres before the stop line and half a car length past it, over the
  whole width of the arm) into the junction without having been below 0.1 m/s inside the zone.
* **Off-road** (LB1.0's ``OutsideRouteLanesTest``): the ego is outside the lanes when its centre is
  farther than ``lane_width / 2 + 1.3`` m from every lane centre, or in a lane of the opposite
  direction outside junctions. Whenever the ego passes dense route points, the route metres it
  advanced count towards the total and, if it is outside the lanes at that moment, towards the
  off-road metres; the percentage is off-road / total route progress (not the odometer).
* **Route deviation** (ends the route): the nearest of the next 6 dense points is >= 30 m away, or
  the distance driven while >= 15 m from the route exceeds 30 % of the route length.
* **Agent blocked** (ends the route): speed < 0.1 m/s for more than 180 s.
* **Timeout** (ends the route): simulated time > 0.8 s/m × route length + 5 s; with
  ``rules="lb2"`` leaderboard 2.0's ``RouteTimeoutBehavior``: 300 s, plus for every route metre
  the ego advances the time it takes at 10 % of the speed limit.

On top of LB1.0's, LB2.0's **minimum speed** (:mod:`pcsg_bench.envs.min_speed`) is measured on
every route with Bench2Drive's **efficiency** (the same measure on 20 segments) and its
**comfort** (:mod:`pcsg_bench.envs.comfort`, computed when the route ends), and the **scenario
timeouts** of LB2.0's route-blocking classes are reported
(:mod:`pcsg_bench.envs.scenarios.base`; while one runs, the agent-blocked test is off, as
LB2.0's ``AC_SwitchActorBlockedTest`` turns it off); their events (``min_speed_infractions``,
``scenario_timeouts``) count only in the LB2.0 scores, never in LB1.0's
(:data:`~pcsg_bench.core.events.LB2_INFRACTION_KEYS`), and ``summary()`` keeps them out of
``infractions``.

Events are JSON dicts ``{type, time, position, other, message}`` (LB1.0 messages, built by
:func:`pcsg_bench.core.events.make_event`), reported in the step they happen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.core.events import INFRACTION_KEYS, RouteStatus, make_event
from pcsg_bench.envs.actors.base import ActorKind
from pcsg_bench.envs.comfort import ComfortConfig, ComfortMonitor
from pcsg_bench.envs.min_speed import MinSpeedConfig, MinSpeedTest, surrounding_traffic_speed
from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.signals import RED
from pcsg_bench.envs.road.town import ARM_DIRECTIONS

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["CriteriaConfig", "RouteCriteria", "RouteStatus"]

# The ego's rear segment checked against red lights: from TAIL_NEAR × half-length behind its centre
# to TAIL_FAR metres behind its rear bumper (LB1.0's RunningRedLightTest).
TAIL_NEAR = 0.8
TAIL_FAR = 1.0  # [m]
APPROACH_MARGIN = 20.0  # [m] arms are looked up this much beyond ``red_light_distance``
# Ids of lights and stop signs in events: a base, plus 10 × junction, plus the arm's position.
LIGHT_ID_BASE = 100000
STOP_ID_BASE = 200000
ARM_ORDER = "ENWS"
RULES = ("lb1", "lb2")  # whose route timeout (CriteriaConfig.rules)


def _control_id(base: int, junction: int, arm: str) -> int:
    """The event id of a junction arm's light or stop sign."""
    return base + junction * 10 + ARM_ORDER.index(arm)


@dataclass(frozen=True)
class CriteriaConfig:
    """LB1.0 criteria constants (defaults are LB1.0's; change them only for experiments).

    Attributes:
        rc_window: Dense points ahead checked for route completion.
        success_rc: RC above which the route may succeed [%].
        success_distance: The ego must be this close to the goal to succeed [m].
        collision_area: A new collision within this distance of a registered one is ignored [m].
        collision_forget: A registered collision is forgotten once the ego is this far away [m].
        collision_same_actor: The same actor is ignored for this long after a collision [s].
        red_light_distance: Lights whose stop line is within this distance are checked [m].
        stop_speed: Speed below which a stop counts as served [m/s].
        stop_zone: Length of the stop zone before a stop line [m].
        offroad_margin: Off-road beyond lane_width/2 plus this margin from every lane centre [m].
        deviation_distance: Route deviation when the next dense points are all this far [m].
        deviation_window: Dense points checked for deviation.
        offroute_distance: Distance from the route counted as off-route driving [m].
        offroute_fraction: Off-route driving above this fraction of the route ends it.
        blocked_speed: Speed under which the ego counts as blocked [m/s].
        blocked_time: Blocked for longer than this ends the route [s].
        timeout_per_m: Timeout allowance per metre of route [s/m].
        timeout_extra: Timeout constant [s].
        rules: ``"lb1"``: leaderboard 1.0's route timeout; ``"lb2"``: leaderboard 2.0's
            (the suites of leaderboard-2.0 routes set it, :attr:`RouteSuite.leaderboard`).
        lb2_timeout_min: LB2.0's route timeout before the ego advances (``MIN_TIMEOUT``) [s].
        lb2_timeout_speed_fraction: LB2.0 allows each metre advanced the time it takes at this
            fraction of the speed limit (``TIMEOUT_ROUTE_PERC`` / 100) [-].
        min_speed: LB2.0's minimum-speed and Bench2Drive's efficiency constants.
        comfort: Bench2Drive's comfort bounds and chunking.
    """

    rc_window: int = 3
    success_rc: float = 99.0
    success_distance: float = 10.0
    collision_area: float = 3.0
    collision_forget: float = 5.0
    collision_same_actor: float = 5.0
    red_light_distance: float = 15.0
    stop_speed: float = 0.1
    stop_zone: float = 10.0
    offroad_margin: float = 1.3
    deviation_distance: float = 30.0
    deviation_window: int = 6
    offroute_distance: float = 15.0
    offroute_fraction: float = 0.3
    blocked_speed: float = 0.1
    blocked_time: float = 180.0
    timeout_per_m: float = 0.8
    timeout_extra: float = 5.0
    rules: str = "lb1"
    lb2_timeout_min: float = 300.0
    lb2_timeout_speed_fraction: float = 0.10
    min_speed: MinSpeedConfig = field(default_factory=MinSpeedConfig)
    comfort: ComfortConfig = field(default_factory=ComfortConfig)

    def __post_init__(self) -> None:
        if self.rc_window < 1 or self.deviation_window < 1:
            raise ValueError("CriteriaConfig windows must be >= 1")
        for name in (
            "success_distance",
            "collision_area",
            "stop_zone",
            "deviation_distance",
            "blocked_time",
            "lb2_timeout_min",
            "lb2_timeout_speed_fraction",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"CriteriaConfig.{name} must be positive")
        if self.rules not in RULES:
            raise ValueError(f"CriteriaConfig.rules must be one of {RULES}, got {self.rules!r}")


@dataclass(frozen=True)
class Approach:
    """A junction arm seen by a driver heading into the junction, in the arm's own frame.

    ``along`` is the distance from the junction centre along the arm (the stop line is at
    ``r_stop``), ``across`` the offset to the right of a driver heading in (the incoming lanes are
    at ``0 … n_lanes × lane_width``, the oncoming ones at negative offsets). The checks span
    ``|across| <= half_width``: both carriageways, parking strips and sidewalks.

    Attributes:
        junction: Junction id.
        arm: Arm name.
        cx: Junction centre x [m].
        cy: Junction centre y [m].
        ux: x of the unit vector from the centre out along the arm.
        uy: y of that vector.
        r_stop: Distance from the centre to the stop line [m].
        half_width: Half the width the checks cover: curb + sidewalk [m].
    """

    junction: int
    arm: str
    cx: float
    cy: float
    ux: float
    uy: float
    r_stop: float
    half_width: float

    @classmethod
    def of(cls, town, junction: int, arm: str) -> Approach:
        j = town.junctions[junction]
        ux, uy = ARM_DIRECTIONS[arm]
        half = j.arms[arm].curb + town.spec.sidewalk_width
        return cls(junction, arm, j.center[0], j.center[1], ux, uy, j.r_stop, half)

    def local(self, x: float, y: float) -> tuple[float, float]:
        """``(along, across)`` of a world point."""
        dx, dy = x - self.cx, y - self.cy
        # The right of a driver heading in (along -u) is (-uy, ux).
        return dx * self.ux + dy * self.uy, -dx * self.uy + dy * self.ux

    def heading_in(self, yaw: float) -> bool:
        """Whether a heading points into the junction (within 90° of the inward direction)."""
        return math.cos(yaw) * self.ux + math.sin(yaw) * self.uy < 0.0

    def crosses(self, p: tuple[float, float], q: tuple[float, float], r: float) -> bool:
        """Whether the segment ``p → q`` crosses the line ``along = r`` inward, within the width."""
        a0, c0 = self.local(*p)
        a1, c1 = self.local(*q)
        if not (a0 >= r > a1):
            return False
        f = (a0 - r) / (a0 - a1) if a0 != a1 else 0.0
        return abs(c0 + f * (c1 - c0)) <= self.half_width


def collision_key(kind: str) -> str:
    """LB1.0 infraction key of a collision with an actor of ``kind``."""
    if kind == ActorKind.PEDESTRIAN:
        return "collisions_pedestrian"
    if kind in (ActorKind.CAR, ActorKind.CYCLIST):
        return "collisions_vehicle"
    return "collisions_layout"


class RouteCriteria:
    """All LB1.0 criteria of one route, updated once per env step.

    Args:
        route: The route being driven.
        world: The world (for the ego, lanes, signals and collisions).
        config: Criteria constants.
    """

    def __init__(self, route: Route, world: World, config: CriteriaConfig | None = None) -> None:
        self.route = route
        self.world = world
        self.config = config or CriteriaConfig()
        self.town = world.town
        self.index = 0
        self.route_completion = 0.0
        self.status = RouteStatus.RUNNING
        self.counts = dict.fromkeys(INFRACTION_KEYS, 0)
        self.events: list[dict] = []
        self.driven = 0.0
        self.outside_m = 0.0
        self.offroute_m = 0.0
        self.blocked_for = 0.0
        cfg = self.config
        if cfg.rules == "lb2":  # grows as the ego advances (_update_completion)
            self.timeout = cfg.lb2_timeout_min
            limit = world.town.spec.speed_limit
            self._timeout_per_m = 1.0 / (cfg.lb2_timeout_speed_fraction * limit)
        else:
            self.timeout = cfg.timeout_per_m * route.length + cfg.timeout_extra
            self._timeout_per_m = 0.0
        self._collisions: list[tuple[float, float]] = []
        self._last_actor: tuple[int, float] | None = None
        self._last_light: tuple[int, str] | None = None
        self._stop_zone: tuple[int, str] | None = None  # the zone the ego is in
        self._served_zone: tuple[int, str] | None = None  # the zone where it last stopped
        self._prev_center: tuple[float, float] | None = None
        self._approach_cache: dict[tuple[int, str], Approach] = {}
        self.progress_m = 0.0  # route metres passed (OutsideRouteLanesTest's total)
        self._outside = False
        self._prev_tail: tuple[float, float] | None = None
        self._prev_odometer = world.ego.odometer
        self._dense = route.dense
        self._fwd = np.stack([np.cos(route.dense_heading), np.sin(route.dense_heading)], axis=1)
        ms = self.config.min_speed
        length = float(route.dense_s[-1])
        self.min_speed = MinSpeedTest(length, ms.checkpoints, ms)  # LB2.0's criterion
        self.efficiency = MinSpeedTest(length, ms.efficiency_checkpoints, ms)  # Bench2Drive's
        ego = world.ego
        self._comfort = ComfortMonitor(world.dt, ego.speed, ego.heading)
        self.comfort: float | None = None  # Bench2Drive's comfort, once the route has ended

    @property
    def done(self) -> bool:
        """Whether the route has ended (completed or failed)."""
        return self.status != RouteStatus.RUNNING

    @property
    def off_road(self) -> bool:
        """Whether the ego was off-road or against the traffic at the last update."""
        return self._outside

    @property
    def outside_pct(self) -> float:
        """Route progress made outside the lanes, in % of the route progress (LB1.0)."""
        return 100.0 * self.outside_m / self.progress_m if self.progress_m > 1e-9 else 0.0

    @property
    def route_completion_m(self) -> float:
        """Route metres completed."""
        return self.route.length * self.route_completion / 100.0

    def _event(self, kind: str, position, other: dict | None = None) -> dict:
        ev = make_event(
            kind, self.world.time, (float(position[0]), float(position[1])), other
        ).to_json()
        self.counts[kind] += 1
        self.events.append(ev)
        return ev

    # ------------------------------------------------------------------------ update
    def update(self) -> list[dict]:
        """Evaluate every criterion for the step just simulated; returns this step's events."""
        if self.done:
            return []
        new = self._update_lb1()
        progress = float(self.route.dense_s[self.index])
        scenarios = self.world.scenarios
        lb2 = [] if scenarios is None else scenarios.take_events()
        ego_speed = self.world.ego.speed
        traffic = surrounding_traffic_speed(self.world, self.config.min_speed)
        slow = self.min_speed.update(progress, ego_speed, traffic)
        self.efficiency.update(progress, ego_speed, traffic)
        self._comfort.update(ego_speed, self.world.ego.heading)
        if self.done:
            slow += self.min_speed.finish(progress)
            self.efficiency.finish(progress)
            self.comfort = self._comfort.fraction(self.config.comfort)
        lb2 += [self._min_speed_event(pct) for pct in slow if pct < 100.0]
        self.events += lb2
        return new + lb2

    def _min_speed_event(self, pct: float) -> dict:
        ego = self.world.ego
        position = (float(ego.position[0]), float(ego.position[1]))
        event = make_event("min_speed_infractions", self.world.time, position, percentage=pct)
        return event.to_json()

    def _update_lb1(self) -> list[dict]:
        """LB1.0's criteria for the step just simulated; returns their events."""
        world, cfg = self.world, self.config
        ego = world.ego
        x, y = float(ego.position[0]), float(ego.position[1])
        new: list[dict] = []
        step_dist = ego.odometer - self._prev_odometer
        self._prev_odometer = ego.odometer
        self.driven += step_dist
        new += self._update_collisions(x, y)
        approaches = self._approaches(x, y)
        new += self._update_red_light(ego, approaches)
        new += self._update_stop(ego, approaches)
        new += self._update_offroad(ego, x, y)
        self._update_completion(x, y)
        # Route ends.
        goal = self._dense[-1]
        if (
            self.route_completion > cfg.success_rc
            and math.hypot(x - goal[0], y - goal[1]) < cfg.success_distance
        ):
            self.route_completion = 100.0
            self.status = RouteStatus.COMPLETED
            return new
        if self._deviated(x, y, step_dist):
            new.append(self._event("route_dev", (x, y)))
            self.status = RouteStatus.DEVIATED
            return new
        self.blocked_for = self.blocked_for + world.dt if ego.speed < cfg.blocked_speed else 0.0
        if world.scenarios is not None and world.scenarios.blocked_test_suspended:
            self.blocked_for = 0.0  # LB2.0: off while a scenario's timeout runs
        if self.blocked_for > cfg.blocked_time:
            new.append(self._event("vehicle_blocked", (x, y)))
            self.status = RouteStatus.BLOCKED
            return new
        if world.time > self.timeout:
            new.append(self._event("route_timeout", (x, y)))
            self.status = RouteStatus.TIMEOUT
        return new

    def _update_completion(self, x: float, y: float) -> None:
        n = len(self._dense)
        before = self.index
        for i in range(self.index + 1, min(self.index + 1 + self.config.rc_window, n)):
            wx, wy = self._dense[i]
            fx, fy = self._fwd[i]
            if (x - wx) * fx + (y - wy) * fy > 0.0:
                self.index = i
        if self.index != before:
            # OutsideRouteLanesTest: the route metres just passed count in the total, and in the
            # off-road metres when the ego is outside its lanes (or in a wrong one) right now.
            advanced = float(self.route.dense_s[self.index] - self.route.dense_s[before])
            self.progress_m += advanced
            self.timeout += advanced * self._timeout_per_m  # LB2.0's rule only
            if self._outside:
                self.outside_m += advanced
                self.counts["outside_route_lanes"] = 1
        self.route_completion = 100.0 * float(self.route.dense_s[self.index]) / self.route.length

    def _deviated(self, x: float, y: float, step_dist: float) -> bool:
        cfg = self.config
        seg = self._dense[self.index : self.index + cfg.deviation_window]
        d = float(np.min(np.hypot(seg[:, 0] - x, seg[:, 1] - y)))
        if d >= cfg.offroute_distance:
            self.offroute_m += step_dist
        return (
            d >= cfg.deviation_distance
            or self.offroute_m > cfg.offroute_fraction * self.route.length
        )

    def _update_collisions(self, x: float, y: float) -> list[dict]:
        cfg = self.config
        t = self.world.time
        self._collisions = [
            p for p in self._collisions if math.hypot(p[0] - x, p[1] - y) <= cfg.collision_forget
        ]
        out = []
        for actor, kind, type_id in self.world.ego_collisions:
            aid = int(actor.actor_id)
            if (
                self._last_actor is not None
                and self._last_actor[0] == aid
                and t - self._last_actor[1] < cfg.collision_same_actor
            ):
                continue
            if any(math.hypot(p[0] - x, p[1] - y) < cfg.collision_area for p in self._collisions):
                continue
            self._collisions.append((x, y))
            self._last_actor = (aid, t)
            out.append(self._event(collision_key(kind), (x, y), {"id": aid, "type": type_id}))
        return out

    def _approaches(self, x: float, y: float) -> list[Approach]:
        """The junction arms whose stop line lies within ``red_light_distance`` + 20 m."""
        out = []
        radius = self.config.red_light_distance + APPROACH_MARGIN
        for j, name, _arm in self.world.nearby_arms(x, y, radius):
            key = (j, name)
            ap = self._approach_cache.get(key)
            if ap is None:
                ap = self._approach_cache[key] = Approach.of(self.town, j, name)
            out.append(ap)
        return out

    def _update_red_light(self, ego, approaches: list[Approach]) -> list[dict]:
        hl = 0.5 * ego.LENGTH
        c, s = math.cos(ego.heading), math.sin(ego.heading)
        x, y = float(ego.position[0]), float(ego.position[1])
        tail_close = (x - TAIL_NEAR * hl * c, y - TAIL_NEAR * hl * s)
        tail_far = (x - (hl + TAIL_FAR) * c, y - (hl + TAIL_FAR) * s)
        prev = self._prev_tail or tail_far
        self._prev_tail = tail_far
        out = []
        world = self.world
        for ap in approaches:
            j, name = ap.junction, ap.arm
            if self.town.junctions[j].arms[name].signal_head is None:
                continue
            if (j, name) == self._last_light or not ap.heading_in(ego.heading):
                continue
            if not ap.crosses(prev, tail_close, ap.r_stop):
                continue
            if world.signals.state(j, name, world.time) != RED:
                continue
            self._last_light = (j, name)
            light_id = _control_id(LIGHT_ID_BASE, j, name)
            out.append(
                self._event("red_light", (x, y), {"id": light_id, "type": "traffic.traffic_light"})
            )
        return out

    def _stop_zone_of(self, ego, approaches: list[Approach]) -> Approach | None:
        """The stop-controlled approach whose zone holds the ego's centre, heading in."""
        x, y = float(ego.position[0]), float(ego.position[1])
        inner = 0.5 * ego.LENGTH
        for ap in approaches:
            if not self.town.junctions[ap.junction].arms[ap.arm].stop_controlled:
                continue
            along, across = ap.local(x, y)
            if (
                ap.r_stop - inner <= along <= ap.r_stop + self.config.stop_zone
                and abs(across) <= ap.half_width
                and ap.heading_in(ego.heading)
            ):
                return ap
        return None

    def stop_zone(self) -> tuple[int, str] | None:
        """The stop-sign approach ``(junction, arm)`` whose zone the ego is in, if any."""
        ego = self.world.ego
        ap = self._stop_zone_of(
            ego, self._approaches(float(ego.position[0]), float(ego.position[1]))
        )
        return None if ap is None else (ap.junction, ap.arm)

    @property
    def stop_pending(self) -> bool:
        """Whether the ego is inside a stop zone it has not served yet (the ``stop_sign`` label)."""
        return self._stop_zone is not None and self._stop_zone != self._served_zone

    def _update_stop(self, ego, approaches: list[Approach]) -> list[dict]:
        """Serve a stop zone below ``stop_speed``; entering the junction unserved is an infraction."""
        x, y = float(ego.position[0]), float(ego.position[1])
        prev = self._prev_center or (x, y)
        self._prev_center = (x, y)
        out = []
        inner = 0.5 * ego.LENGTH
        for ap in approaches:
            if not self.town.junctions[ap.junction].arms[ap.arm].stop_controlled:
                continue
            if not (ap.heading_in(ego.heading) and ap.crosses(prev, (x, y), ap.r_stop - inner)):
                continue
            if self._served_zone != (ap.junction, ap.arm):
                stop_id = _control_id(STOP_ID_BASE, ap.junction, ap.arm)
                other = {"id": stop_id, "type": "traffic.stop"}
                out.append(self._event("stop_infraction", (x, y), other))
            self._served_zone = None
        zone = self._stop_zone_of(ego, approaches)
        self._stop_zone = None if zone is None else (zone.junction, zone.arm)
        if self._stop_zone is not None and ego.speed < self.config.stop_speed:
            self._served_zone = self._stop_zone
        return out

    def is_outside(self, ego) -> tuple[bool, bool]:
        """``(outside_lanes, wrong_direction)`` for the ego's current position."""
        table = self.town.table
        info = self.town.lane_info
        hits = self.world.ego_lane_hits
        margin = self.config.offroad_margin
        if not any(abs(h.lateral) <= table.width[h.lane] / 2 + margin for h in hits):
            return True, False
        on_lane = [h for h in hits if abs(h.lateral) <= table.width[h.lane] / 2]
        if not on_lane or any(info[h.lane].kind == "connector" for h in on_lane):
            return False, False
        h = on_lane[0]
        d = abs((ego.heading - h.heading + math.pi) % (2 * math.pi) - math.pi)
        return False, d > math.pi / 2

    def _update_offroad(self, ego, x: float, y: float) -> list[dict]:
        """Whether the ego is outside its lanes now (the metres are counted by route progress)."""
        outside, wrong = self.is_outside(ego)
        bad = outside or wrong
        out = []
        if bad and not self._outside:
            ev = make_event("outside_route_lanes", self.world.time, (x, y)).to_json()
            self.events.append(ev)
            out.append(ev)
        self._outside = bad
        return out

    def summary(self) -> dict:
        """Totals for ``info`` and the evaluator's record."""
        return {
            "status": self.status,
            "route_completion": self.route_completion,
            "route_completion_m": self.route_completion_m,
            "route_length": self.route.length,
            "driven_m": self.driven,
            "outside_route_lanes_m": self.outside_m,
            "outside_route_lanes_pct": self.outside_pct,
            "infractions": dict(self.counts),
            "timeout": self.timeout,
            "min_speed_pct": list(self.min_speed.values),
            "efficiency_pct": list(self.efficiency.values),
            "comfort": self.comfort,
        }
