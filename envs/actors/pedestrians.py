"""Pedestrians: walking the sidewalk network and crossing at crosswalks.

Pedestrians walk along the edges of the town's pedestrian network (sidewalk stretches and
crosswalks), choosing a random next edge at each node. Before a crosswalk they wait at the curb:
at signalised junctions for the walk phase, elsewhere for a gap (no vehicle that would reach the
crossing within ``gap_time`` seconds); in both cases never into a vehicle standing on the
crossing. Once on a crosswalk they keep going. Vehicles treat a pedestrian on the road as an
obstacle in every lane it stands in or will reach within 1.5 s (see :mod:`traffic`).

Scripted pedestrians (scenarios) may instead walk a straight segment (``Pedestrian.jaywalk``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.envs.actors.base import Pedestrian

if TYPE_CHECKING:
    from pcsg_bench.envs.world import World

__all__ = ["PedestrianConfig", "PedestrianManager"]

# Geometry [m].
SPAWN_SPACING = 2.0  # spawn candidates every this far along sidewalk edges...
SPAWN_END_MARGIN = 1.0  # ... from this far after an edge's start to this far before its end
HEADING_SPAN = 0.5  # a walker's heading is the direction between the points this far around it
LANE_SEARCH = 2.2  # lanes whose centre is this close to a walker on the road are checked...
ON_LANE_MARGIN = 0.4  # ... and blocked when it stands within this of the lane's edge


@dataclass(frozen=True)
class PedestrianConfig:
    """Pedestrian parameters.

    Attributes:
        density: Pedestrians per km of sidewalk within ``radius`` [1/km].
        radius: Pedestrians are simulated within this distance of the ego [m].
        spawn_min_radius: After the first step, new pedestrians appear at least this far away [m].
        speed_min: Slowest walking speed [m/s].
        speed_max: Fastest walking speed [m/s].
        despawn_margin: Pedestrians beyond ``radius + despawn_margin`` are removed [m].
        initial_min_radius: At reset, pedestrians appear at least this far from the ego [m].
        spawn_interval: Time between two spawn rounds after the first step [s].
        spawn_max_per_round: Pedestrians spawned per round after the first step at most.
        lateral_offset_max: Walkers keep within this of the sidewalk's centre line [m].
        cross_prob: Probability of taking a crosswalk when a node offers one.
        gap_time: At unsignalised crossings, required time before the next vehicle arrives [s].
        crossing_margin: A vehicle within this of a crosswalk stands on it [m].
        moving_speed: Vehicles slower than this do not count for the crossing gap [m/s].
        lookahead: A pedestrian on the road blocks the lanes it will reach within this time [s].
        standing_speed: A walker slower than this blocks only the lanes it stands in [m/s].
    """

    density: float = 12.0
    radius: float = 120.0
    spawn_min_radius: float = 80.0
    speed_min: float = 1.0
    speed_max: float = 1.6
    despawn_margin: float = 20.0
    initial_min_radius: float = 5.0
    spawn_interval: float = 1.0
    spawn_max_per_round: int = 2
    lateral_offset_max: float = 0.8
    cross_prob: float = 0.5
    gap_time: float = 4.0
    crossing_margin: float = 0.5
    moving_speed: float = 0.5
    lookahead: float = 1.5
    standing_speed: float = 0.1

    def __post_init__(self) -> None:
        if self.density < 0:
            raise ValueError("PedestrianConfig.density must be >= 0")
        if not 0 < self.spawn_min_radius < self.radius:
            raise ValueError("PedestrianConfig needs 0 < spawn_min_radius < radius")
        if not 0 < self.speed_min <= self.speed_max:
            raise ValueError("PedestrianConfig speeds must be positive and ordered")
        if not 0.0 <= self.cross_prob <= 1.0:
            raise ValueError("PedestrianConfig.cross_prob must be in [0, 1]")


class PedestrianManager:
    """Owns and steps the pedestrians of a world.

    Args:
        world: The world.
        config: Pedestrian parameters.
    """

    def __init__(self, world: World, config: PedestrianConfig) -> None:
        self.world = world
        self.config = config
        town = world.town
        self.town = town
        self.peds: list[Pedestrian] = []
        self.cum: list[np.ndarray] = []
        for e in town.ped_edges:
            seg = np.linalg.norm(np.diff(e.points, axis=0), axis=1)
            self.cum.append(np.concatenate([[0.0], np.cumsum(seg)]))
        self.edge_len = [float(c[-1]) for c in self.cum]
        # Spawn candidates: points every 2 m along sidewalk edges.
        pts, ids, ds = [], [], []
        for e, cum in zip(town.ped_edges, self.cum, strict=True):
            if e.kind != "sidewalk":
                continue
            for d in np.arange(SPAWN_END_MARGIN, cum[-1] - SPAWN_END_MARGIN, SPAWN_SPACING):
                pts.append(self._point(e.id, d))
                ids.append(e.id)
                ds.append(d)
        self._spawn_xy = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        self._spawn_edge = np.asarray(ids, dtype=np.int64)
        self._spawn_d = np.asarray(ds, dtype=np.float64)
        # Lanes crossing each crosswalk, with the approach lanes feeding them.
        self.cw_lanes: dict[int, list[tuple[int, float, float]]] = {}
        for j in town.junctions:
            for conn, crossings in j.crossings.items():
                for cw, sa, sb in crossings:
                    self.cw_lanes.setdefault(cw, []).append((conn, sa, sb))
        self._last_spawn = -math.inf
        self._target = 0
        self._entries: list[tuple[Pedestrian, int, float]] = []

    # ------------------------------------------------------------------ geometry
    def _point(self, edge: int, d: float) -> tuple[float, float]:
        pts = self.town.ped_edges[edge].points
        cum = self.cum[edge]
        d = min(max(d, 0.0), cum[-1])
        k = min(int(np.searchsorted(cum, d, side="right")) - 1, len(pts) - 2)
        f = (d - cum[k]) / max(cum[k + 1] - cum[k], 1e-9)
        return (
            pts[k][0] + (pts[k + 1][0] - pts[k][0]) * f,
            pts[k][1] + (pts[k + 1][1] - pts[k][1]) * f,
        )

    def _pose(self, p: Pedestrian) -> tuple[float, float, float]:
        """World position and heading of a walker on its edge."""
        edge = p.edge
        length = self.edge_len[edge]
        d = p.d if p.forward else length - p.d
        x, y = self._point(edge, d)
        ahead, behind = min(d + HEADING_SPAN, length), max(d - HEADING_SPAN, 0.0)
        x2, y2 = self._point(edge, ahead if p.forward else behind)
        x1, y1 = self._point(edge, behind if p.forward else ahead)
        h = math.atan2(y2 - y1, x2 - x1)
        return x - p.offset * math.sin(h), y + p.offset * math.cos(h), h

    # ------------------------------------------------------------------ lifecycle
    def spawn(
        self,
        edge: int,
        d: float,
        forward: bool = True,
        speed: float | None = None,
        offset: float | None = None,
    ) -> Pedestrian:
        """Create a pedestrian on a network edge (``d`` metres from its start in its direction)."""
        rng = self.world.rng
        c = self.config
        p = Pedestrian(
            actor_id=self.world.next_actor_id(),
            edge=edge,
            forward=forward,
            d=d,
            speed=float(rng.uniform(c.speed_min, c.speed_max)) if speed is None else speed,
            offset=self._draw_offset() if offset is None else offset,
        )
        p.speed = p.walk_speed
        p.crossing = self.town.ped_edges[edge].kind == "crosswalk"
        x, y, h = self._pose(p)
        p.position[:] = (x, y)
        p.heading = h
        self.peds.append(p)
        return p

    def spawn_scripted(
        self, start: tuple[float, float], end: tuple[float, float], speed: float
    ) -> Pedestrian:
        """Create a pedestrian that walks the straight segment ``start`` → ``end`` (scenarios)."""
        p = Pedestrian(
            self.world.next_actor_id(), edge=-1, forward=True, d=0.0, speed=speed, offset=0.0
        )
        p.jaywalk = (np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64))
        p.position[:] = start
        p.heading = math.atan2(end[1] - start[1], end[0] - start[0])
        p.speed = speed
        p.crossing = True
        self.peds.append(p)
        return p

    def remove(self, p: Pedestrian) -> None:
        """Remove a pedestrian from the world."""
        self.peds.remove(p)

    def populate(self, initial: bool) -> None:
        """Keep the simulated disc around the ego at the target density."""
        c = self.config
        center = self.world.focus_point()
        if center is None or len(self._spawn_xy) == 0:
            return
        ex, ey = center
        limit = (c.radius + c.despawn_margin) ** 2
        t = self.world.time
        for p in list(self.peds):
            far = (p.position[0] - ex) ** 2 + (p.position[1] - ey) ** 2 > limit
            if (far and p.jaywalk is None) or (p.down_until > 0 and t > p.down_until):
                self.remove(p)
        if initial or t - self._last_spawn >= c.spawn_interval:
            self._last_spawn = t
            d2 = np.sum((self._spawn_xy - (ex, ey)) ** 2, axis=1)
            inner = c.initial_min_radius**2 if initial else c.spawn_min_radius**2
            self._cand = np.flatnonzero((d2 <= c.radius**2) & (d2 >= inner))
            in_disc = np.count_nonzero(d2 <= c.radius**2)  # spawn candidates, SPAWN_SPACING apart
            self._target = round(c.density * in_disc * SPAWN_SPACING / 1000.0)
        free = [p for p in self.peds if p.jaywalk is None]
        missing = self._target - len(free)
        if missing <= 0 or len(self._cand) == 0:
            return
        rng = self.world.rng
        for _ in range(missing if initial else min(missing, c.spawn_max_per_round)):
            k = int(self._cand[int(rng.integers(len(self._cand)))])
            edge, d = int(self._spawn_edge[k]), float(self._spawn_d[k])
            forward = bool(rng.random() < 0.5)
            self.spawn(edge, d if forward else self.edge_len[edge] - d, forward=forward)

    # ---------------------------------------------------------------------- step
    def step(self, dt: float) -> None:
        """Move every pedestrian by ``dt`` seconds."""
        t = self.world.time
        for p in self.peds:
            if p.down_until > 0:
                p.speed = 0.0
                continue
            if p.jaywalk is not None:
                self._step_scripted(p, dt)
                continue
            if p.waiting:
                if self._may_cross(p, t):
                    p.waiting = False
                    p.crossing = True
                else:
                    p.speed = 0.0
                    continue
            p.speed = p.walk_speed
            p.d += p.walk_speed * dt
            length = self.edge_len[p.edge]
            if p.d >= length:
                node = self.town.ped_edges[p.edge].b if p.forward else self.town.ped_edges[p.edge].a
                self._next_edge(p, node, p.d - length)
            x, y, h = self._pose(p)
            p.position[0] = x
            p.position[1] = y
            p.heading = h
        self._entries = self._compute_entries()

    def _step_scripted(self, p: Pedestrian, dt: float) -> None:
        start, end = p.jaywalk
        seg = end - start
        length = float(np.linalg.norm(seg))
        p.d = min(p.d + p.speed * dt, length)
        pos = start + seg * (p.d / max(length, 1e-9))
        p.position[0], p.position[1] = float(pos[0]), float(pos[1])
        if p.d >= length:
            p.speed = 0.0
            p.crossing = False

    def _next_edge(self, p: Pedestrian, node: int, rest: float) -> None:
        rng = self.world.rng
        options = [e for e in self.town.ped_adjacency[node] if e != p.edge] or [p.edge]
        cross = [e for e in options if self.town.ped_edges[e].kind == "crosswalk"]
        walk = [e for e in options if self.town.ped_edges[e].kind != "crosswalk"]
        if cross and (not walk or rng.random() < self.config.cross_prob):
            choice = cross[int(rng.integers(len(cross)))]
        else:
            choice = walk[int(rng.integers(len(walk)))]
        edge = self.town.ped_edges[choice]
        p.edge = choice
        p.forward = edge.a == node
        p.crossing = False
        if edge.kind == "crosswalk":
            p.d = 0.0
            p.offset = self._draw_offset()
            p.waiting = True
        else:
            p.d = min(rest, self.edge_len[choice])
            p.offset = self._draw_offset()

    def _draw_offset(self) -> float:
        """A walker's lateral offset from the sidewalk's centre line (drawn from the world's rng)."""
        m = self.config.lateral_offset_max
        return float(self.world.rng.uniform(-m, m))

    def _may_cross(self, p: Pedestrian, t: float) -> bool:
        c = self.config
        cw = self.town.ped_edges[p.edge].crosswalk
        signals = self.world.signals
        if signals.is_signalised(cw) and not signals.walk(cw, t):
            return False
        buckets = self.world.traffic.buckets
        info = self.town.lane_info
        for lane, sa, sb in self.cw_lanes.get(cw, ()):
            for e in buckets.get(lane, ()):
                if e.front > sa - c.crossing_margin and e.rear < sb + c.crossing_margin:
                    return False  # a vehicle is on the crossing
                if not signals.is_signalised(cw) and e.rear < sa and e.speed > c.moving_speed:
                    if (sa - e.front) / e.speed < c.gap_time:
                        return False
            if signals.is_signalised(cw):
                continue
            # Vehicles still on the approach lanes feeding this connector.
            for pred in info[lane].predecessors:
                length = self.world.town.table.length[pred]
                for e in buckets.get(pred, ()):
                    if e.speed > c.moving_speed and (length - e.front + sa) / e.speed < c.gap_time:
                        return False
        return True

    # --------------------------------------------------------------- road entries
    def _compute_entries(self) -> list[tuple[Pedestrian, int, float]]:
        entries = []
        table = self.town.table
        look = self.config.lookahead
        for p in self.peds:
            if not (p.crossing or p.jaywalk is not None) or p.down_until > 0:
                continue
            x, y = float(p.position[0]), float(p.position[1])
            points = [(x, y)]
            if p.speed > self.config.standing_speed:
                points.append(
                    (
                        x + math.cos(p.heading) * p.speed * look,
                        y + math.sin(p.heading) * p.speed * look,
                    )
                )
            seen = set()
            for px, py in points:
                for hit in table.locate(px, py, max_lateral=LANE_SEARCH):
                    on_lane = abs(hit.lateral) <= table.width[hit.lane] / 2 + ON_LANE_MARGIN
                    if on_lane and hit.lane not in seen:
                        seen.add(hit.lane)
                        entries.append((p, hit.lane, hit.s))
        return entries

    def on_road_entries(self) -> list[tuple[Pedestrian, int, float]]:
        """``(pedestrian, lane, s)`` for every lane a pedestrian on the road blocks."""
        return self._entries
