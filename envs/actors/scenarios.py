"""Route scenarios (the CARLA leaderboard's, as TransFuser's Town05 routes use them).

A scenario is attached to a route and triggered by the ego's progress along it — never by time:

* ``S1``: obstacles (a broken-down car with cones) blocking the route's lane on a multi-lane
  road, placed at reset ``at`` route metres; the way around is the neighbour lane.
* ``S3``: an occluded pedestrian: a van parked at the curb hides a pedestrian who steps out and
  crosses the road at ``speed`` (default 3.8 m/s) at route metres ``at``; released when an ego
  keeping its speed would meet it in its lane (about 12 m ahead at urban speeds).
* ``S4``: a cyclist crossing the road 14 m after the route's turn at junction ``junction`` (route
  order), released (once the ego is in the turn) on the same collision course.
* ``S7`` / ``S8`` / ``S9``: at signalised junction ``junction``, cross traffic runs its red light
  going straight / turning left / turning right across the ego's movement, timed to arrive
  with the ego.
* ``S10``: at unsignalised junction ``junction``, a crossing vehicle does not give way, timed to
  arrive with the ego.

Scenario definitions are plain dicts (``{"type": "S3", "at": 240.0}``), so suites can list them as
data. :func:`attach_scenarios` builds them for a world and registers their per-step update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.envs.actors.base import CYCLIST_DIMENSIONS, ActorKind, Dimensions
from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.road.town import CCW_NEXT, OPPOSITE, Conflict

if TYPE_CHECKING:
    from pcsg_bench.envs.road.routes import Route
    from pcsg_bench.envs.world import World

__all__ = [
    "SCENARIO_TYPES",
    "Scenario",
    "ScenarioConfig",
    "attach_scenarios",
    "place_broken_down_car",
    "validate_scenario",
]

SCENARIO_TYPES = ("S1", "S3", "S4", "S7", "S8", "S9", "S10")
_RUNNER_MOVE = {"S7": "straight", "S8": "left", "S9": "right"}

# The ego's progress is searched among the dense route points this far behind / ahead of the last.
PROGRESS_BACK = 3
PROGRESS_AHEAD = 40
LANE_SEARCH = 4.0  # [m] the route's lane is looked up within this of the dense route point
# Scenario geometry [m]. Crossers start beyond the right curb and walk / ride to beyond the left.
PEDESTRIAN_START = 1.5  # S3's walker, from the sidewalk just past the van's front...
PEDESTRIAN_END = 1.2  # ... to beyond the far curb
CYCLIST_START = 1.0
CYCLIST_END = 1.5
CYCLIST_AFTER_TURN = 14.0  # S4 crosses this far after the end of the route's turn
OCCLUDER = Dimensions(5.0, 2.0, 2.4)  # S3's parked van...
OCCLUDER_CURB_OFFSET = 1.2  # ... centred this far beyond the curb (its side 0.2 m beyond it)...
OCCLUDER_BEFORE = 3.5  # ... and this far before the crossing point
BROKEN_DOWN_CAR = Dimensions(4.6, 1.9, 1.5)
CONE = Dimensions(0.4, 0.4, 0.7)
CONE_PLACES = ((4.5, 0.8), (6.5, -0.8))  # (behind the car's centre, left of it) of each cone
RUNNER_MIN_S = 5.0  # a runner starts at least this far into its approach lane...
RUNNER_LINE_GAP = 3.0  # ... and at least this far before its stop line
# Background vehicles within these margins of a runner's footprint are removed when it appears.
RUNNER_CLEAR_LENGTH = 1.0
RUNNER_CLEAR_WIDTH = 0.5


@dataclass(frozen=True)
class ScenarioConfig:
    """Speeds and timing of the scenarios (a definition's own ``speed`` or ``trigger`` wins).

    Attributes:
        pedestrian_speed: S3's walker [m/s].
        cyclist_speed: S4's cyclist [m/s].
        runner_speed: The crossing vehicle of S7-S10 [m/s].
        runner_trigger: S7-S10 are released this many route metres before the junction [m].
        release_min_ego_speed: S3/S4 are timed for an ego at least this fast [m/s].
        release_margin: S3/S4 are released this much before the exact collision course [m].
        runner_min_ego_speed: S7-S10 runners are timed for an ego at least this fast [m/s].
    """

    pedestrian_speed: float = 3.8
    cyclist_speed: float = 4.0
    runner_speed: float = 8.0
    runner_trigger: float = 30.0
    release_min_ego_speed: float = 3.0
    release_margin: float = 1.0
    runner_min_ego_speed: float = 4.0


def validate_scenario(spec: dict, route: Route, town) -> None:
    """Check a scenario definition against its route.

    Raises:
        ValueError: Unknown type, missing or out-of-range anchor, or a junction of the wrong
            control for the type.
    """
    kind = spec.get("type")
    if kind not in SCENARIO_TYPES:
        raise ValueError(f"unknown scenario type {kind!r}; valid types: {SCENARIO_TYPES}")
    if kind in ("S1", "S3"):
        at = spec.get("at")
        if not isinstance(at, (int, float)) or not 0 < at < route.length:
            raise ValueError(
                f"{kind} needs 'at' (route metres in (0, {route.length:.0f})), got {at!r}"
            )
    else:
        k = spec.get("junction")
        if not isinstance(k, int) or not 0 <= k < len(route.junctions):
            raise ValueError(f"{kind} needs 'junction' (0..{len(route.junctions) - 1}), got {k!r}")
        control = town.junctions[route.junctions[k][0]].control
        if kind in _RUNNER_MOVE and control != "signal":
            raise ValueError(f"{kind} needs a signalised junction, junction {k} is {control}")
        if kind == "S10" and control == "signal":
            raise ValueError("S10 needs an unsignalised junction")
        if kind in _RUNNER_MOVE or kind == "S10":
            if not runner_candidates(town, route, k, kind):
                raise ValueError(f"{kind}: no movement at junction {k} can cross the ego's path")


class _Progress:
    """The ego's distance along the route (nearest dense point, tracked forwards)."""

    def __init__(self, route: Route) -> None:
        self.route = route
        self.index = 0

    def __call__(self, world: World) -> float:
        ego = world.ego
        dense = self.route.dense
        lo = max(0, self.index - PROGRESS_BACK)
        hi = min(len(dense), self.index + PROGRESS_AHEAD)
        d2 = (dense[lo:hi, 0] - ego.position[0]) ** 2 + (dense[lo:hi, 1] - ego.position[1]) ** 2
        self.index = lo + int(np.argmin(d2))
        return float(self.route.dense_s[self.index])


@dataclass
class Scenario:
    """A built scenario: its definition and its state.

    Attributes:
        spec: The definition.
        fired: Whether it has been triggered (its actors are in the world).
        fired_at: Simulated time of the trigger [s].
        actors: Actors it created.
    """

    spec: dict
    fired: bool = False
    fired_at: float | None = None
    actors: tuple = ()
    meet: tuple | None = (
        None  # runners: (approach lane, its zone middle, the ego's zone route metres)
    )


def _route_pose(route: Route, s: float) -> tuple[float, float, float, int]:
    i = int(np.clip(np.searchsorted(route.dense_s, s), 0, len(route.dense) - 1))
    return float(route.dense[i, 0]), float(route.dense[i, 1]), float(route.dense_heading[i]), i


def _offset(
    x: float, y: float, h: float, lateral: float, along: float = 0.0
) -> tuple[float, float]:
    """Point ``along`` ahead and ``lateral`` to the left of a pose."""
    return (
        x + along * math.cos(h) - lateral * math.sin(h),
        y + along * math.sin(h) + lateral * math.cos(h),
    )


class ScenarioRunner:
    """Triggers a route's scenarios from the ego's progress (called by :meth:`World.step`).

    Args:
        world: The world the scenarios play in.
        route: The route whose scenarios they are.
        config: Speeds and timing (defaults: :class:`ScenarioConfig`).
    """

    def __init__(self, world: World, route: Route, config: ScenarioConfig | None = None) -> None:
        self.world = world
        self.route = route
        self.config = config or ScenarioConfig()
        self.progress = _Progress(route)
        self.scenarios: list[Scenario] = []
        for spec in route.scenarios:
            validate_scenario(spec, route, world.town)
            sc = Scenario(dict(spec))
            self.scenarios.append(sc)
            if spec["type"] == "S1":
                self._place_obstacles(sc)
            elif spec["type"] == "S3":
                self._place_occluder(sc)

    # ------------------------------------------------------------------------ update
    def update(self) -> None:
        cfg = self.config
        s = self.progress(self.world)
        for sc in self.scenarios:
            if sc.fired:
                continue
            kind = sc.spec["type"]
            if kind in ("S3", "S4"):
                # Released on a collision course: when the ego, keeping its speed (at least
                # 3 m/s), would reach the crossing as the walker or cyclist reaches its lane.
                if kind == "S4" and s < self._junction_start(sc.spec["junction"]):
                    continue  # the cyclist waits until the ego has entered the turn
                front = s + 0.5 * self.world.ego.LENGTH
                at, reach = self._crossing_point(sc)
                default = cfg.pedestrian_speed if kind == "S3" else cfg.cyclist_speed
                speed = float(sc.spec.get("speed", default))
                v_ego = max(self.world.ego.speed, cfg.release_min_ego_speed)
                lead = v_ego * reach / speed + cfg.release_margin
                if at - front <= lead:
                    if kind == "S3":
                        self._release_pedestrian(sc)
                    else:
                        self._release_cyclist(sc, sc.spec["junction"])
            elif kind in _RUNNER_MOVE or kind == "S10":
                k = sc.spec["junction"]
                start = self._junction_start(k)
                lead = float(sc.spec.get("trigger", cfg.runner_trigger))
                if start - s <= lead:
                    self._release_runner(sc, k, start - s)

    def _crossing_point(self, sc: Scenario) -> tuple[float, float]:
        """Route metres of an S3/S4 crossing and the crosser's distance to the ego's lane centre."""
        if sc.spec["type"] == "S3":
            at, margin = float(sc.spec["at"]), PEDESTRIAN_START
        else:
            end = float(self.route.dense_s[self.route.junction_spans()[sc.spec["junction"]][1]])
            at, margin = min(end + CYCLIST_AFTER_TURN, self.route.length - 1.0), CYCLIST_START
        _x, _y, _h, right_curb, _left = self._crossing_geometry(at)
        return at, right_curb + margin

    def _junction_start(self, k: int) -> float:
        return float(self.route.dense_s[self.route.junction_spans()[k][0]])

    def _fire(self, sc: Scenario, *actors) -> None:
        sc.fired = True
        sc.fired_at = self.world.time
        sc.actors = tuple(actors)

    # ------------------------------------------------------------------------- S1
    def _place_obstacles(self, sc: Scenario) -> None:
        """A broken-down car in the route lane and two cones behind it."""
        world = self.world
        x, y, h, i = _route_pose(self.route, float(sc.spec["at"]))
        lane = int(self.route.dense_lane[i])
        info = world.town.lane_info[lane]
        if info.kind != "road" or (info.left is None and info.right is None):
            raise ValueError(f"S1 at {sc.spec['at']} m is not on a multi-lane road")
        self._fire(sc, *place_broken_down_car(world, x, y, h))

    # ------------------------------------------------------------------------- S3
    def _crossing_geometry(self, s_route: float) -> tuple[float, float, float, float, float]:
        """Pose on the centre of the route's lane and the lateral distances to its curbs.

        The lane's own centre, not the dense route point: during a lane change the route runs
        between two lanes, and the curbs are where they are.
        """
        world = self.world
        x, y, h, i = _route_pose(self.route, s_route)
        lane = int(self.route.dense_lane[i])
        table = world.town.table
        hit = next((t for t in table.locate(x, y, max_lateral=LANE_SEARCH) if t.lane == lane), None)
        if hit is not None:
            x, y, h = table.pose(lane, hit.s)
        info = world.town.lane_info[lane]
        w = world.town.table.width[lane]
        curb = world.town.roads[info.road].curb if info.road >= 0 else w
        # The lane centre sits (lane_pos + 0.5) lane widths to the right of the centre line.
        offset = (info.lane_pos + 0.5) * w
        return x, y, h, curb - offset, curb + offset

    def _place_occluder(self, sc: Scenario) -> None:
        """S3's van, parked at the right curb just before the crossing point (static, at reset)."""
        x, y, h, right_curb, _left = self._crossing_geometry(float(sc.spec["at"]))
        # Its inner side 0.2 m beyond the curb: it hides the sidewalk without blocking the lane.
        vx, vy = _offset(x, y, h, -(right_curb + OCCLUDER_CURB_OFFSET), -OCCLUDER_BEFORE)
        sc.actors = (self.world.add_obstacle(vx, vy, h, *OCCLUDER, "parked_van"),)

    def _release_pedestrian(self, sc: Scenario) -> None:
        x, y, h, right_curb, left_curb = self._crossing_geometry(float(sc.spec["at"]))
        # From the sidewalk just past the van's front, out of the ego's sight until it steps out.
        start = _offset(x, y, h, -(right_curb + PEDESTRIAN_START))
        end = _offset(x, y, h, left_curb + PEDESTRIAN_END)
        speed = float(sc.spec.get("speed", self.config.pedestrian_speed))
        ped = self.world.pedestrians.spawn_scripted(start, end, speed)
        self._fire(sc, *sc.actors, ped)

    # ------------------------------------------------------------------------- S4
    def _release_cyclist(self, sc: Scenario, k: int) -> None:
        world = self.world
        at, _reach = self._crossing_point(sc)
        x, y, h, right_curb, left_curb = self._crossing_geometry(at)
        start = _offset(x, y, h, -(right_curb + CYCLIST_START))
        end = _offset(x, y, h, left_curb + CYCLIST_END)
        speed = float(sc.spec.get("speed", self.config.cyclist_speed))
        bike = world.pedestrians.spawn_scripted(start, end, speed)
        bike.kind = ActorKind.CYCLIST
        bike.LENGTH, bike.WIDTH, bike.height = CYCLIST_DIMENSIONS
        bike.diagonal = math.hypot(CYCLIST_DIMENSIONS.length, CYCLIST_DIMENSIONS.width)
        bike.heading = math.atan2(end[1] - start[1], end[0] - start[0])
        self._fire(sc, bike)

    # --------------------------------------------------------------- S7-S9, S10
    def _release_runner(self, sc: Scenario, k: int, ego_dist: float) -> None:
        """A crossing vehicle that ignores its light / right of way, timed to meet the ego."""
        world = self.world
        town = world.town
        info = town.lane_info
        kind = sc.spec["type"]
        candidates = runner_candidates(town, self.route, k, kind)
        if not candidates:
            self._fire(sc)  # nothing can conflict here (kept fired so it is not retried)
            return
        zone, runner_conn = candidates[0]
        speed = float(sc.spec.get("speed", self.config.runner_speed))
        info = town.lane_info
        ego = world.ego
        # Placed so that, both keeping their speeds, the centres meet in the middle of the
        # conflict zone (a collision course only for an ego that does not react).
        v_ego = max(ego.speed, self.config.runner_min_ego_speed)
        t_meet = (ego_dist + 0.5 * (zone.start + zone.end)) / v_ego
        lane = info[runner_conn].predecessors[0]
        length = town.table.length[lane]
        back = speed * t_meet - 0.5 * (zone.other_start + zone.other_end)  # before its stop line
        s = float(np.clip(length - back, RUNNER_MIN_S, length - RUNNER_LINE_GAP))
        v = world.traffic.new_vehicle(
            lane, s, speed=speed, desired_speed=speed, next_connector=runner_conn
        )
        v.ignores_rules = True
        self._clear_spawn_area(v)
        self._fire(sc, v)

    def _clear_spawn_area(self, runner) -> None:
        """Remove background vehicles the runner would appear inside (solids never overlap)."""
        traffic = self.world.traffic
        area = footprint(runner)
        area = Footprint(
            area.x,
            area.y,
            area.yaw,
            area.half_length + RUNNER_CLEAR_LENGTH,
            area.half_width + RUNNER_CLEAR_WIDTH,
        )
        for other in list(traffic.vehicles):
            if other is not runner and penetration(area, footprint(other)).depth > 0.0:
                traffic.remove_vehicle(other)


def place_broken_down_car(world: World, x: float, y: float, heading: float) -> tuple:
    """S1's obstacles: a broken-down car centred at ``(x, y)`` and two cones behind it."""
    car = world.add_obstacle(x, y, heading, *BROKEN_DOWN_CAR, "broken_down_car")
    cones = []
    for back, lat in CONE_PLACES:
        cx, cy = _offset(x, y, heading, lat, -back)
        cones.append(world.add_obstacle(cx, cy, heading, *CONE, "cone"))
    return (car, *cones)


def runner_candidates(town, route: Route, k: int, kind: str) -> list[tuple[Conflict, int]]:
    """Connectors a S7-S10 runner can take to cut across the ego's movement at junction ``k``.

    ``(conflict zone on the ego's connector, runner connector)``, preferring traffic from the
    ego's right, then its left, as CARLA's junction scenarios do. S7/S8/S9 need a straight /
    left / right movement; S10 any movement from a side arm.
    """
    info = town.lane_info
    j, arm, conn = route.junctions[k]
    junction = town.junctions[j]
    move = _RUNNER_MOVE.get(kind)
    out = []
    for c in junction.connectors:
        ci = info[c]
        if ci.from_arm == arm or (move is not None and ci.movement != move):
            continue
        if kind == "S10" and ci.from_arm == OPPOSITE[arm]:
            continue  # crossing traffic comes from the side
        zone = next(
            (z for z in junction.conflicts.get(conn, ()) if z.other == c and z.kind != "diverge"),
            None,
        )
        if zone is not None:
            out.append((zone, c))
    right = _right_arm(arm)
    out.sort(key=lambda zc: (info[zc[1]].from_arm != right, zc[1]))
    return out


def _right_arm(arm: str) -> str:
    """The arm on the right of a driver approaching from ``arm`` (heading into the junction)."""
    return CCW_NEXT[arm]


def attach_scenarios(
    world: World, route: Route, config: ScenarioConfig | None = None
) -> ScenarioRunner:
    """Build a route's scenarios in a world and register them for per-step updates."""
    runner = ScenarioRunner(world, route, config)
    world.scenarios = runner
    return runner
