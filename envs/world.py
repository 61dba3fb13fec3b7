"""The simulated world: a town, its signals, the ego and the actors around it, stepped at 10 Hz.

:class:`World` owns one episode's state: the highway-env ``Road`` (network, vehicles, obstacles),
the signal controller, the traffic and pedestrian managers, static props, the ego and the
episode's random generator (every random choice draws from it, so the same seed and the same
controls give the same episode). :meth:`World.step` advances pedestrians, background vehicles and
the ego by ``dt``, then resolves the ego's contacts and detects collisions among background
actors (counted for traffic health).

Solids are solid, as in CARLA: no step ends with the ego inside a vehicle, cyclist, obstacle,
building, pole or parked car. A step that would take it into one, by a new or a continuing
contact, does not happen (the ego stays at its pre-step pose with speed 0), so a driver that keeps
pushing against a stopped car stays behind it and is ended by the blocked criterion; a vehicle
that moves into the ego is put back where it was (anything else pushes the ego out). The vehicle
touched is stopped, and a background vehicle pointing into the ego (or into another vehicle)
stays stopped while they touch. Pedestrians are knocked down. Contacts are reported every step;
the route criteria turn them into LB1.0's de-duplicated collision events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from highway_env.road.road import Road

from pcsg_bench.envs.actors.base import (
    Actor,
    ActorKind,
    BackgroundVehicle,
    Pedestrian,
    RoadUser,
    StaticObstacle,
)
from pcsg_bench.envs.actors.contacts import footprint, penetration
from pcsg_bench.envs.actors.ego import EgoSpec, EgoVehicle
from pcsg_bench.envs.actors.pedestrians import PedestrianConfig, PedestrianManager
from pcsg_bench.envs.actors.traffic import TrafficManager
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.road.lanes import LaneHit
from pcsg_bench.envs.road.signals import SignalController
from pcsg_bench.envs.road.town import Arm, Town
from pcsg_bench.envs.road.town_model import (
    BUILDING_ID_BASE,
    PARKED_CAR_HEIGHT,
    PARKED_CAR_ID_BASE,
    POLE_ID_BASE,
)

__all__ = ["EgoContact", "LayoutSolid", "World", "WorldConfig"]

LAYOUT_CELL = 20.0  # [m] grid cell of the layout solids' index
ARM_CELL = 50.0  # [m] grid cell of the junction arms' index (nearby_arms reaches <= 50 m)
EGO_LANE_SEARCH = 4.5  # [m] lanes whose centre is this close to the ego are its lane hits
OBSTACLE_LANE_SEARCH = 4.0  # [m] lanes this close to a static obstacle are checked for it
# The ego drives in a lane it is within this of the edge of, heading within this angle of it.
EGO_LANE_MARGIN = 0.5  # [m]
EGO_LANE_HEADING = math.radians(60)
STOP_SEARCH_LANES = 6  # lanes followed ahead of the ego looking for the next stop line
# Bounding margins around a vehicle's half diagonal within which a pedestrian is tested [m].
EGO_PEDESTRIAN_REACH = 0.5
TRAFFIC_PEDESTRIAN_REACH = 0.3

# LB1.0-style type ids of the other party in collision events.
TYPE_IDS = {
    ActorKind.CAR: "vehicle.car",
    ActorKind.CYCLIST: "vehicle.bicycle",
    ActorKind.PEDESTRIAN: "walker.pedestrian",
    ActorKind.OBSTACLE: "static.prop",
    ActorKind.LAYOUT: "static.building",
}


@dataclass(frozen=True)
class WorldConfig:
    """World parameters.

    Attributes:
        dt: Env step [s] (10 Hz like TransFuser's data; the ego integrates sub-steps).
        traffic: Background vehicles.
        pedestrians: Pedestrians.
        ego: Ego vehicle dimensions and limits.
        knockdown_time: A pedestrian (or S4 cyclist) that is hit is down this long, then
            removed [s].
        pedestrian_hit_slowdown: Fraction of its speed the ego keeps when it hits a pedestrian.
        contact_hold: A vehicle the ego touches stays stopped this long [s].
        crash_hold: Two background vehicles that collide stay stopped this long [s].
        pedestrian_hit_speed: Background vehicles slower than this do not hit pedestrians [m/s].
    """

    dt: float = 0.1
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    pedestrians: PedestrianConfig = field(default_factory=PedestrianConfig)
    ego: EgoSpec = field(default_factory=EgoSpec)
    knockdown_time: float = 5.0
    pedestrian_hit_slowdown: float = 0.7
    contact_hold: float = 3.0
    crash_hold: float = 2.0
    pedestrian_hit_speed: float = 0.5

    def __post_init__(self) -> None:
        if not 0.01 <= self.dt <= 0.5:
            raise ValueError("WorldConfig.dt must be in [0.01, 0.5] s")


class EgoContact(NamedTuple):
    """A contact of the ego in the step just simulated (the criteria make events of them).

    Attributes:
        actor: What the ego touches.
        kind: Its :class:`ActorKind` name.
        type_id: LB1.0-style type id of the other party (``vehicle.car``, ``static.prop``...).
    """

    actor: Actor
    kind: str
    type_id: str


class LayoutSolid:
    """A static prop of the town for collisions and sensors (building, pole, parked car), or a
    flat one on the road that nothing collides with (``ActorKind.FLAT``: debris).

    An :class:`~pcsg_bench.envs.actors.base.Actor` without a speed (not a road user).
    """

    __slots__ = (
        "LENGTH",
        "WIDTH",
        "actor_id",
        "diagonal",
        "heading",
        "height",
        "kind",
        "label",
        "position",
    )

    def __init__(
        self,
        actor_id: int,
        x: float,
        y: float,
        length: float,
        width: float,
        yaw: float,
        height: float,
        kind: str,
        label: str,
    ) -> None:
        self.actor_id = actor_id
        self.position = np.array([x, y], dtype=np.float64)
        self.LENGTH = length
        self.WIDTH = width
        self.heading = yaw
        self.height = height
        self.kind = kind
        self.label = label
        self.diagonal = math.hypot(length, width)

    def polygon(self) -> np.ndarray:
        """Closed footprint polygon (5, 2), highway-env's convention."""
        return _rect_polygon(
            self.position[0], self.position[1], self.LENGTH, self.WIDTH, self.heading
        )


def _rect_polygon(x: float, y: float, length: float, width: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * length, 0.5 * width
    pts = [(-hl, -hw), (-hl, hw), (hl, hw), (hl, -hw), (-hl, -hw)]
    return np.array([(x + px * c - py * s, y + px * s + py * c) for px, py in pts])


CONTACT_CLEARANCE = 0.01  # [m] left between the ego and a solid it was pushed out of


@dataclass(frozen=True)
class _EgoPose:
    """The ego's state before a step, to put it back when it drives into a solid."""

    x: float
    y: float
    heading: float
    speed: float
    odometer: float

    @classmethod
    def of(cls, ego: EgoVehicle) -> _EgoPose:
        return cls(
            float(ego.position[0]), float(ego.position[1]), ego.heading, ego.speed, ego.odometer
        )

    def restore(self, ego: EgoVehicle, dt: float) -> None:
        """Back to this pose, stopped: the step's motion did not happen."""
        ego.position[0], ego.position[1], ego.heading = self.x, self.y, self.heading
        ego.accel = -self.speed / dt
        ego.yaw_rate = 0.0
        ego.speed = 0.0
        ego.odometer = self.odometer


class World:
    """One episode of the simulated town.

    Args:
        town: The town (shared, never mutated).
        config: World parameters.
        seed: Seed of the episode's generator.
    """

    def __init__(self, town: Town, config: WorldConfig | None = None, seed: int = 0) -> None:
        self.town = town
        self.config = config or WorldConfig()
        self.dt = self.config.dt
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.time = 0.0
        self._next_id = 1
        # Where traffic and pedestrians are simulated around (None: around the ego). Set it to
        # study traffic at a fixed place independently of the ego.
        self.focus: tuple[float, float] | None = None
        self.scenarios = None  # a route's ScenarioRunner (see pcsg_bench.envs.scenarios)
        # highway-env's container: vehicles (ego first) and road objects (obstacles).
        self.road = Road(
            network=town.network,
            vehicles=[],
            road_objects=[],
            np_random=np.random.RandomState(self.seed % (2**32)),
        )
        self.signals = SignalController(town, self.rng)
        self.ego: EgoVehicle | None = None
        self.ego_lane_hits: list[LaneHit] = []
        self.ego_collisions: list[EgoContact] = []
        self._ego_contacts: set[int] = set()
        self.traffic = TrafficManager(self, self.config.traffic)
        self.pedestrians = PedestrianManager(self, self.config.pedestrians)
        self.obstacles: list[StaticObstacle] = []
        self.flat_props: list[LayoutSolid] = []  # debris: seen by the sensors, never touched
        self.background_crashes = 0
        self.crash_log: list[tuple[float, dict, dict]] = []
        self.pedestrian_hits_by_traffic = 0
        self._bg_contacts: set[tuple[int, int]] = set()
        self._build_layout()
        self._arm_index = self._build_arm_index()

    # -------------------------------------------------------------------- identities
    def next_actor_id(self) -> int:
        """A new unique actor id (ego = 0)."""
        self._next_id += 1
        return self._next_id

    # ------------------------------------------------------------------------ layout
    def _build_layout(self) -> None:
        """Static solids on a coarse grid: buildings, poles and parked cars."""
        town = self.town
        solids: list[LayoutSolid] = []
        b, p, c = town.buildings, town.poles, town.parked_cars
        for k in range(len(b)):
            solids.append(
                LayoutSolid(
                    BUILDING_ID_BASE + k,
                    b.cx[k],
                    b.cy[k],
                    2 * b.half_length[k],
                    2 * b.half_width[k],
                    b.yaw[k],
                    b.height[k],
                    ActorKind.LAYOUT,
                    "building",
                )
            )
        for k in range(len(p)):
            size = 2 * p.radius[k]
            solids.append(
                LayoutSolid(
                    POLE_ID_BASE + k,
                    p.x[k],
                    p.y[k],
                    size,
                    size,
                    0.0,
                    p.height[k],
                    ActorKind.LAYOUT,
                    "pole",
                )
            )
        for k in range(len(c)):
            solids.append(
                LayoutSolid(
                    PARKED_CAR_ID_BASE + k,
                    c.cx[k],
                    c.cy[k],
                    2 * c.half_length[k],
                    2 * c.half_width[k],
                    c.yaw[k],
                    PARKED_CAR_HEIGHT,
                    ActorKind.OBSTACLE,
                    "parked_car",
                )
            )
        self.layout = solids
        self._layout_cell = LAYOUT_CELL
        cell = LAYOUT_CELL
        grid: dict[tuple[int, int], list[LayoutSolid]] = {}
        for s in solids:
            r = 0.5 * s.diagonal
            x0, x1 = math.floor((s.position[0] - r) / cell), math.floor((s.position[0] + r) / cell)
            y0, y1 = math.floor((s.position[1] - r) / cell), math.floor((s.position[1] + r) / cell)
            for i in range(x0, x1 + 1):
                for j in range(y0, y1 + 1):
                    grid.setdefault((i, j), []).append(s)
        self._layout_grid = grid

    def layout_near(self, x: float, y: float) -> list[LayoutSolid]:
        """Static solids whose footprint may touch the 20 m cell around a point."""
        key = (math.floor(x / LAYOUT_CELL), math.floor(y / LAYOUT_CELL))
        return self._layout_grid.get(key, [])

    def _build_arm_index(self) -> dict[tuple[int, int], list[tuple[int, str, Arm]]]:
        grid: dict[tuple[int, int], list[tuple[int, str, Arm]]] = {}
        for j in self.town.junctions:
            for name, arm in j.arms.items():
                mid = arm.stop_line.mean(axis=0)
                key = (math.floor(mid[0] / ARM_CELL), math.floor(mid[1] / ARM_CELL))
                grid.setdefault(key, []).append((j.id, name, arm))
        return grid

    def nearby_arms(self, x: float, y: float, radius: float) -> list[tuple[int, str, Arm]]:
        """Junction arms whose stop line lies within about ``radius`` (<= 50 m) of a point."""
        out = []
        cx, cy = math.floor(x / ARM_CELL), math.floor(y / ARM_CELL)
        for i in (cx - 1, cx, cx + 1):
            for j in (cy - 1, cy, cy + 1):
                for item in self._arm_index.get((i, j), ()):
                    mid = item[2].stop_line.mean(axis=0)
                    if (mid[0] - x) ** 2 + (mid[1] - y) ** 2 <= radius * radius:
                        out.append(item)
        return out

    def focus_point(self) -> tuple[float, float] | None:
        """Centre of the simulated disc: :attr:`focus` if set, else the ego's position."""
        if self.focus is not None:
            return self.focus
        if self.ego is None:
            return None
        return (float(self.ego.position[0]), float(self.ego.position[1]))

    # --------------------------------------------------------------------------- ego
    def spawn_ego(self, lane: int, s: float, speed: float = 0.0) -> EgoVehicle:
        """Place the ego (footprint centre) at lane coordinates, heading along the lane."""
        x, y, h = self.town.table.pose(lane, s)
        ego = EgoVehicle(self.config.ego, (x, y), h, speed)
        ego.road = self.road
        ego.lane_index = self.town.lane_info[lane].index
        ego.lane = self.town.lanes[lane]
        self.ego = ego
        self.road.vehicles.insert(0, ego)
        self.ego_lane_hits = self.town.table.locate(x, y, max_lateral=EGO_LANE_SEARCH)
        return ego

    def add_obstacle(
        self,
        x: float,
        y: float,
        heading: float,
        length: float,
        width: float,
        height: float,
        label: str,
    ) -> StaticObstacle:
        """Add a static obstacle (debris, cone, broken-down car) and let traffic see it."""
        ob = StaticObstacle(self.next_actor_id(), (x, y), heading, length, width, height, label)
        ob.road = self.road
        self.obstacles.append(ob)
        self.road.objects.append(ob)
        margin = 0.5 * width
        lanes = [
            (h.lane, h.s)
            for h in self.town.table.locate(x, y, max_lateral=OBSTACLE_LANE_SEARCH)
            if abs(h.lateral) <= self.town.table.width[h.lane] / 2 + margin
        ]
        self.traffic.add_static(ob, lanes)
        return ob

    def remove_obstacle(self, ob: StaticObstacle) -> None:
        """Remove a static obstacle (a scenario's prop that is destroyed)."""
        self.obstacles.remove(ob)
        self.road.objects.remove(ob)
        self.traffic.remove_static(ob)

    def add_flat_prop(
        self, x: float, y: float, heading: float, length: float, width: float, height: float
    ) -> LayoutSolid:
        """Add flat debris on the road (ControlLoss's props, physics off): the sensors draw it,
        everyone drives over it, nothing collides with it."""
        prop = LayoutSolid(
            self.next_actor_id(), x, y, length, width, heading, height, ActorKind.FLAT, "debris"
        )
        self.flat_props.append(prop)
        return prop

    def populate(self) -> None:
        """Fill the simulated disc around the ego with vehicles and pedestrians (at reset)."""
        self.traffic._build_buckets()
        self.traffic.populate(initial=True)
        self.pedestrians.populate(initial=True)
        self.traffic._build_buckets()

    # -------------------------------------------------------------------------- step
    def step(self, control: tuple[float, float, float] | None = None) -> None:
        """Advance the world by ``dt`` with the ego's ``(steer, throttle, brake)``."""
        dt = self.dt
        ego = self.ego
        if ego is not None and control is not None:
            ego.apply_control(*control)
        if self.scenarios is not None:
            self.scenarios.update()
        self.pedestrians.step(dt)
        self.traffic.step(dt)
        if ego is not None:
            prev = _EgoPose.of(ego)
            ego.step(dt)
        self.time += dt
        if ego is not None:
            self.ego_collisions = self._ego_collisions(prev)
            x, y = float(ego.position[0]), float(ego.position[1])
            self.ego_lane_hits = self.town.table.locate(x, y, max_lateral=EGO_LANE_SEARCH)
            # Standing as the background traffic counts it (the ego is in its waiting order).
            if ego.speed < self.config.traffic.stopped_speed:
                ego.stopped_since = self.time if ego.stopped_since is None else ego.stopped_since
            else:
                ego.stopped_since = None
        self._background_collisions()
        self.traffic.populate(initial=False)
        self.pedestrians.populate(initial=False)

    # -------------------------------------------------------------------- collisions
    def _ego_candidates(self) -> list[Actor]:
        ego = self.ego
        x, y = float(ego.position[0]), float(ego.position[1])
        reach = 0.5 * ego.diagonal
        out: list[Actor] = []
        for v in self.traffic.vehicles:
            r = reach + 0.5 * v.diagonal
            if abs(v.position[0] - x) < r and abs(v.position[1] - y) < r:
                out.append(v)
        for p in self.pedestrians.peds:
            if (
                p.down_until < 0
                and abs(p.position[0] - x) < reach + EGO_PEDESTRIAN_REACH
                and abs(p.position[1] - y) < reach + EGO_PEDESTRIAN_REACH
            ):
                out.append(p)
        for ob in self.obstacles:
            r = reach + 0.5 * ob.diagonal
            if abs(ob.position[0] - x) < r and abs(ob.position[1] - y) < r:
                out.append(ob)
        for s in self.layout_near(x, y):
            r = reach + 0.5 * s.diagonal
            if abs(s.position[0] - x) < r and abs(s.position[1] - y) < r:
                out.append(s)
        return out

    def _ego_collisions(self, prev: _EgoPose) -> list[EgoContact]:
        """Contacts of the step just integrated; no step ends with the ego inside a solid.

        Pedestrians are knocked down (the ego loses 30 % of its speed and drives on, as before).
        Any other contact, new or continuing, is with a solid: the ego is put back to its
        pre-step pose with speed 0, as a car in CARLA is stopped by what it drives into, and a
        driver that keeps pushing stays there until the blocked criterion ends the route. A
        background vehicle that drove into the ego is put back to its own pre-step pose; anything
        still overlapping after that pushes the ego out along the contact normal.
        Every contact is returned (the criteria de-duplicate them into events).
        """
        ego = self.ego
        me = footprint(ego)
        hits = []
        contacts = set()
        solid = False
        for other in self._ego_candidates():
            if penetration(me, footprint(other)).depth <= 0.0:
                continue
            kind = other.kind
            aid = int(other.actor_id)
            contacts.add(aid)
            hits.append(EgoContact(other, kind, TYPE_IDS.get(kind, "static.prop")))
            if isinstance(other, Pedestrian):
                # Walkers, and the scripted cyclists of S4, are knocked down (removed later).
                self._knock_down(other)
                if kind == ActorKind.PEDESTRIAN:
                    ego.speed *= self.config.pedestrian_hit_slowdown
                    continue
            solid = True
            if isinstance(other, BackgroundVehicle):
                self._hold_after_contact(other, new=aid not in self._ego_contacts)
        if solid:
            prev.restore(ego, self.dt)
            # A vehicle that drove into the ego's pre-step pose did not get there either.
            me = footprint(ego)
            for other in self._solids_near_ego():
                if isinstance(other, BackgroundVehicle):
                    if penetration(me, footprint(other)).depth > 0.0:
                        self.traffic.undo_step(other)
            self._separate_ego()
        self._ego_contacts = contacts
        return hits

    def _hold_after_contact(self, v: BackgroundVehicle, new: bool) -> None:
        """Stop a vehicle the ego touched; one pointing at the ego stays stopped while in contact."""
        ego = self.ego
        if new:
            v.crashed_until = self.time + self.config.contact_hold
            v.speed = 0.0
            # A scenario's rule breaker that hit the ego is a normal driver again: it sees the
            # ego from now on instead of pushing on along its script.
            v.ignores_rules = False
        self._hold_if_pointing_at(v, ego)

    def _hold_if_pointing_at(self, v: BackgroundVehicle, other: Actor) -> None:
        """A vehicle pointing into what it touches stays put this step: the one ahead drives out
        of the contact, nobody drives through."""
        dx, dy = other.position[0] - v.position[0], other.position[1] - v.position[1]
        if dx * math.cos(v.heading) + dy * math.sin(v.heading) > 0.0:
            v.crashed_until = max(v.crashed_until, self.time + self.dt)
            v.speed = 0.0

    def _solids_near_ego(self) -> list[Actor]:
        return [o for o in self._ego_candidates() if not isinstance(o, Pedestrian)]

    def _separate_ego(self, iterations: int = 4) -> None:
        """Push the ego out of any solid still overlapping it (one that moved into the ego)."""
        ego = self.ego
        for _ in range(iterations):
            me = footprint(ego)
            deepest = None
            for other in self._solids_near_ego():
                pen = penetration(me, footprint(other))
                if pen.depth > 0.0 and (deepest is None or pen.depth > deepest.depth):
                    deepest = pen
            if deepest is None:
                return
            push = deepest.depth + CONTACT_CLEARANCE
            ego.position[0] += push * deepest.nx
            ego.position[1] += push * deepest.ny

    def _background_collisions(self) -> None:
        """Contacts among background vehicles and with pedestrians (traffic health)."""
        contacts = self._vehicle_contacts()
        self._pedestrians_hit_by_traffic()
        self._bg_contacts = contacts

    def _vehicle_contacts(self) -> set[tuple[int, int]]:
        """Count new vehicle-vehicle contacts and hold the vehicles; returns every contact pair."""
        vs = self.traffic.vehicles
        contacts: set[tuple[int, int]] = set()
        if len(vs) < 2:
            return contacts
        pos = np.array([v.position for v in vs])
        reach = np.array([0.5 * v.diagonal for v in vs])
        d = np.abs(pos[:, None, :] - pos[None, :, :]).max(axis=2)
        close = np.argwhere(np.triu(d < reach[:, None] + reach[None, :], 1))
        for i, k in close:
            a, b = vs[int(i)], vs[int(k)]
            if penetration(footprint(a), footprint(b)).depth <= 0.0:
                continue
            key = (min(a.actor_id, b.actor_id), max(a.actor_id, b.actor_id))
            contacts.add(key)
            if key not in self._bg_contacts:
                self.background_crashes += 1
                self.crash_log.append((self.time, self._snapshot(a), self._snapshot(b)))
                for v in (a, b):
                    v.crashed_until = self.time + self.config.crash_hold
            self._hold_if_pointing_at(a, b)
            self._hold_if_pointing_at(b, a)
        return contacts

    def _pedestrians_hit_by_traffic(self) -> None:
        """Knock down the pedestrians a moving background vehicle touches (and log them)."""
        for v in self.traffic.vehicles:
            if v.speed < self.config.pedestrian_hit_speed:
                continue
            x, y = v.position
            r = 0.5 * v.diagonal + TRAFFIC_PEDESTRIAN_REACH
            for p in self.pedestrians.peds:
                if p.down_until < 0 and abs(p.position[0] - x) < r and abs(p.position[1] - y) < r:
                    if penetration(footprint(v), footprint(p)).depth > 0.0:
                        self.pedestrian_hits_by_traffic += 1
                        hit = {
                            "pedestrian": p.actor_id,
                            "edge": p.edge,
                            "crossing": p.crossing,
                            "waiting": p.waiting,
                            "pos": [round(float(c), 2) for c in p.position],
                        }
                        self.crash_log.append((self.time, self._snapshot(v), hit))
                        self._knock_down(p)

    def _knock_down(self, p: Pedestrian) -> None:
        """A pedestrian (or S4 cyclist) that is hit: down, no longer colliding, removed later."""
        p.down_until = self.time + self.config.knockdown_time
        p.collidable = False
        p.crossing = False

    def _snapshot(self, v: BackgroundVehicle) -> dict:
        """State of a vehicle at a crash, for the traffic-health report."""
        info = self.town.lane_info[v.lane_uid]
        return {
            "id": v.actor_id,
            "kind": v.kind,
            "lane": v.lane_uid,
            "lane_kind": info.kind,
            "junction": info.junction,
            "movement": info.movement,
            "arms": (info.from_arm, info.to_arm),
            "entered": v.junction_entry_time,
            "s": round(v.s, 2),
            "lateral": round(v.lateral, 2),
            "speed": round(v.speed, 2),
            "changing_lane": v.prev_lane is not None,
        }

    # ------------------------------------------------------------------------- views
    def actors(self) -> list[RoadUser]:
        """Every dynamic and static actor except the ego and the town's layout."""
        return [*self.traffic.vehicles, *[p for p in self.pedestrians.peds], *self.obstacles]

    def ego_lane(self) -> LaneHit | None:
        """The lane the ego drives in: the nearest lane under it heading within 60° of the ego."""
        ego = self.ego
        best = None
        for hit in self.ego_lane_hits:
            if abs(hit.lateral) > self.town.table.width[hit.lane] / 2 + EGO_LANE_MARGIN:
                continue
            d = abs((ego.heading - hit.heading + math.pi) % (2 * math.pi) - math.pi)
            if d < EGO_LANE_HEADING and (best is None or abs(hit.lateral) < abs(best.lateral)):
                best = hit
        return best

    def upcoming_stop(
        self, max_distance: float = 30.0, lane_hint: int | None = None
    ) -> tuple[int, str, float] | None:
        """The junction arm whose stop line the ego's lane reaches next within ``max_distance``.

        Returns ``(junction, arm, distance from the ego's front bumper to the line)``.
        """
        hit = self.ego_lane()
        if hit is None:
            return None
        info = self.town.lane_info
        lane, s = hit.lane, hit.s
        dist = self.town.table.length[lane] - s - 0.5 * self.ego.LENGTH
        for _ in range(STOP_SEARCH_LANES):
            li = info[lane]
            if li.ends_at is not None:
                return (li.ends_at[0], li.ends_at[1], dist) if dist <= max_distance else None
            if li.kind == "connector" or not li.successors or dist > max_distance:
                return None
            lane = li.successors[0]
            dist += self.town.table.length[lane]
        return None
