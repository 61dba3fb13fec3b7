"""Lane geometry: the junction turn lane and a sampled lane table with a spatial index.

highway-env's ``StraightLane`` and ``CircularLane`` describe road lanes exactly. A turn inside a
junction between approaches of different widths needs a straight stub plus an arc, which
:class:`TurnLane` (a highway-env ``AbstractLane``) provides.

Exact lane objects are slow to query from Python on every step (numpy on 2-element arrays), so
:class:`LaneTable` samples every lane once at <= 0.5 m spacing. Scalar look-ups (position and heading
at a lane coordinate) then run in pure Python on lists, vectorised look-ups on the concatenated
arrays, and :meth:`LaneTable.locate` finds the lanes under a world point through a uniform grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, LineType

from pcsg_bench.envs.road.frame import wrap_angle

__all__ = ["LaneHit", "LaneTable", "TurnLane"]

# [m] locate() keeps lanes whose nearest sample is within max_lateral + this: the nearest sample
# can lie up to half a sample step along the lane, farther than the lateral offset.
_LOCATE_SEARCH_MARGIN = 1.0


class TurnLane(AbstractLane):
    """A lane made of an optional straight stub, a circular arc and an optional straight stub.

    The arc is tangent to the entry heading at ``start`` and to the exit heading at ``end``; the
    longer of the two tangent legs keeps a straight stub so that the lane meets both end points
    exactly. Lateral coordinates are positive to the left (see :mod:`pcsg_bench.envs.road.frame`).

    Args:
        start: Entry point (world frame) [m].
        start_heading: Entry heading [rad].
        end: Exit point [m].
        end_heading: Exit heading [rad]; must differ from ``start_heading`` by 1°–179°.
        width: Lane width [m].
        speed_limit: Speed limit [m/s].
    """

    def __init__(
        self,
        start: tuple[float, float],
        start_heading: float,
        end: tuple[float, float],
        end_heading: float,
        width: float = AbstractLane.DEFAULT_WIDTH,
        speed_limit: float = 20.0,
    ) -> None:
        self.start = (float(start[0]), float(start[1]))
        self.end = (float(end[0]), float(end[1]))
        self.start_heading = float(start_heading)
        self.end_heading = float(end_heading)
        self.width = float(width)
        self.speed_limit = float(speed_limit)
        self.line_types = [LineType.NONE, LineType.NONE]
        self.forbidden = False
        self.priority = 0
        turn = wrap_angle(self.end_heading - self.start_heading)
        if not math.radians(1.0) < abs(turn) < math.radians(179.0):
            raise ValueError(
                f"TurnLane needs a turn between 1° and 179°, got {math.degrees(turn):.1f}°"
            )
        self.sign = 1.0 if turn > 0 else -1.0
        self.sweep = abs(turn)
        ax, ay = math.cos(self.start_heading), math.sin(self.start_heading)
        bx, by = math.cos(self.end_heading), math.sin(self.end_heading)
        # Corner C = start + t * a = end - u * b (t, u > 0 for a well-posed turn).
        dx, dy = self.end[0] - self.start[0], self.end[1] - self.start[1]
        det = ax * by - ay * bx
        t = (dx * by - dy * bx) / det
        u = (ax * dy - ay * dx) / det
        if t <= 0 or u <= 0:
            raise ValueError("TurnLane end point is not reachable by a single turn from the start")
        tangent = min(t, u)
        self.radius = tangent / math.tan(self.sweep / 2.0)
        self.stub1 = t - tangent
        self.stub2 = u - tangent
        self.arc_length = self.radius * self.sweep
        self.length = self.stub1 + self.arc_length + self.stub2
        p1 = (self.start[0] + self.stub1 * ax, self.start[1] + self.stub1 * ay)
        nx, ny = -ay * self.sign, ax * self.sign  # towards the arc centre
        self.center = (p1[0] + self.radius * nx, p1[1] + self.radius * ny)
        self.phase0 = math.atan2(p1[1] - self.center[1], p1[0] - self.center[0])
        self.arc_end = (self.end[0] - self.stub2 * bx, self.end[1] - self.stub2 * by)
        self._a = (ax, ay)
        self._b = (bx, by)

    def position(self, longitudinal: float, lateral: float) -> np.ndarray:
        s = float(longitudinal)
        h = self.heading_at(s)
        if s <= self.stub1:
            x = self.start[0] + s * self._a[0]
            y = self.start[1] + s * self._a[1]
        elif s <= self.stub1 + self.arc_length:
            phi = self.phase0 + self.sign * (s - self.stub1) / self.radius
            x = self.center[0] + self.radius * math.cos(phi)
            y = self.center[1] + self.radius * math.sin(phi)
        else:
            rest = s - self.stub1 - self.arc_length
            x = self.arc_end[0] + rest * self._b[0]
            y = self.arc_end[1] + rest * self._b[1]
        return np.array([x - lateral * math.sin(h), y + lateral * math.cos(h)])

    def heading_at(self, longitudinal: float) -> float:
        s = float(longitudinal)
        if s <= self.stub1:
            return self.start_heading
        if s <= self.stub1 + self.arc_length:
            return self.start_heading + self.sign * (s - self.stub1) / self.radius
        return self.start_heading + self.sign * self.sweep

    def width_at(self, longitudinal: float) -> float:
        return self.width

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        px, py = float(position[0]), float(position[1])
        best: tuple[float, float, float] | None = None  # (|error|, s, lateral)
        # Entry stub (also covers points before the start).
        rx, ry = px - self.start[0], py - self.start[1]
        s = rx * self._a[0] + ry * self._a[1]
        if s <= self.stub1:
            lat = -rx * self._a[1] + ry * self._a[0]
            best = (abs(lat) + max(0.0, -s), s, lat)
        # Arc.
        cx, cy = px - self.center[0], py - self.center[1]
        r = math.hypot(cx, cy)
        delta = wrap_angle(self.sign * (math.atan2(cy, cx) - self.phase0))
        if 0.0 <= delta <= self.sweep and r > 1e-9:
            lat = self.sign * (self.radius - r)
            cand = (abs(lat), self.stub1 + delta * self.radius, lat)
            if best is None or cand[0] < best[0]:
                best = cand
        # Exit stub (also covers points after the end).
        rx, ry = px - self.arc_end[0], py - self.arc_end[1]
        s2 = rx * self._b[0] + ry * self._b[1]
        if s2 >= 0.0:
            lat = -rx * self._b[1] + ry * self._b[0]
            cand = (abs(lat) + max(0.0, s2 - self.stub2), self.stub1 + self.arc_length + s2, lat)
            if best is None or cand[0] < best[0]:
                best = cand
        if best is None:  # inside the arc's corner wedge: project on the nearer arc end
            d1 = math.hypot(px - self.start[0], py - self.start[1])
            d2 = math.hypot(px - self.end[0], py - self.end[1])
            return (0.0, d1) if d1 <= d2 else (self.length, d2)
        return best[1], best[2]

    @classmethod
    def from_config(cls, config: dict) -> TurnLane:
        return cls(**config)

    def to_config(self) -> dict:
        return {
            "class_path": f"{self.__class__.__module__}.{self.__class__.__name__}",
            "config": {
                "start": list(self.start),
                "start_heading": self.start_heading,
                "end": list(self.end),
                "end_heading": self.end_heading,
                "width": self.width,
                "speed_limit": self.speed_limit,
            },
        }


def sample_lane(lane: AbstractLane, max_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample a lane's centre line uniformly (spacing <= ``max_step``).

    Returns:
        ``(s, xy, heading)`` with shapes (n,), (n, 2), (n,); headings are unwrapped along the
        lane so that linear interpolation between samples is valid.
    """
    n = max(2, math.ceil(lane.length / max_step) + 1)
    s = np.linspace(0.0, float(lane.length), n)
    xy = np.array([lane.position(si, 0.0) for si in s], dtype=np.float64)
    heading = np.unwrap(np.array([lane.heading_at(si) for si in s], dtype=np.float64))
    return s, xy, heading


@dataclass(frozen=True)
class LaneHit:
    """A lane under a queried point.

    Attributes:
        lane: Lane uid.
        s: Longitudinal coordinate of the point on the lane [m] (may be slightly outside [0, L]).
        lateral: Signed lateral offset, positive to the left [m].
        heading: Lane heading at ``s`` [rad].
    """

    lane: int
    s: float
    lateral: float
    heading: float


class LaneTable:
    """Sampled centre lines of every lane, for fast scalar, vectorised and spatial queries.

    Args:
        lanes: The lanes, indexed by their uid (position in the list).
        max_step: Maximum sample spacing [m].
        cell: Spatial grid cell size [m]; queries see lanes within about one cell.
    """

    def __init__(self, lanes: list[AbstractLane], max_step: float = 0.5, cell: float = 8.0) -> None:
        self.n_lanes = len(lanes)
        self.cell = float(cell)
        self.length: list[float] = []
        self.width: list[float] = []
        self.step: list[float] = []
        self._xs: list[list[float]] = []
        self._ys: list[list[float]] = []
        self._hs: list[list[float]] = []
        offsets, gx, gy, gh, gs, glane = [0], [], [], [], [], []
        for uid, lane in enumerate(lanes):
            s, xy, h = sample_lane(lane, max_step)
            self.length.append(float(lane.length))
            self.width.append(float(lane.width_at(0.0)))
            self.step.append(float(s[1] - s[0]))
            self._xs.append(xy[:, 0].tolist())
            self._ys.append(xy[:, 1].tolist())
            self._hs.append(h.tolist())
            gx.append(xy[:, 0])
            gy.append(xy[:, 1])
            gh.append(h)
            gs.append(s)
            glane.append(np.full(len(s), uid, dtype=np.int64))
            offsets.append(offsets[-1] + len(s))
        self.offsets = np.asarray(offsets, dtype=np.int64)
        self.gx = np.concatenate(gx)
        self.gy = np.concatenate(gy)
        self.gh = np.concatenate(gh)
        self.gs = np.concatenate(gs)
        self.glane = np.concatenate(glane)
        self.n_samples_lane = np.diff(self.offsets)
        self.step_arr = np.asarray(self.step)
        self._build_grid()

    # ----------------------------------------------------------------- scalar queries
    def pose(self, lane: int, s: float, lateral: float = 0.0) -> tuple[float, float, float]:
        """World ``(x, y, heading)`` at lane coordinates (pure Python; extrapolates linearly)."""
        xs, ys, hs = self._xs[lane], self._ys[lane], self._hs[lane]
        step = self.step[lane]
        last = len(xs) - 2
        i = int(s / step) if s > 0.0 else 0
        if i > last:
            i = last
        f = s / step - i
        x = xs[i] + (xs[i + 1] - xs[i]) * f
        y = ys[i] + (ys[i + 1] - ys[i]) * f
        h = hs[i] + (hs[i + 1] - hs[i]) * f
        if lateral:
            x -= lateral * math.sin(h)
            y += lateral * math.cos(h)
        return x, y, h

    def heading(self, lane: int, s: float) -> float:
        """Lane heading at ``s`` [rad] (unwrapped along the lane)."""
        hs = self._hs[lane]
        step = self.step[lane]
        i = min(max(int(s / step), 0), len(hs) - 2)
        return hs[i] + (hs[i + 1] - hs[i]) * (s / step - i)

    # ------------------------------------------------------------- vectorised queries
    def poses(
        self, lanes: np.ndarray, s: np.ndarray, lateral: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`pose` for arrays of lane uids and coordinates."""
        lanes = np.asarray(lanes, dtype=np.int64)
        s = np.asarray(s, dtype=np.float64)
        step = self.step_arr[lanes]
        i = np.clip(np.floor(s / step).astype(np.int64), 0, self.n_samples_lane[lanes] - 2)
        f = s / step - i
        g = self.offsets[lanes] + i
        x = self.gx[g] + (self.gx[g + 1] - self.gx[g]) * f
        y = self.gy[g] + (self.gy[g + 1] - self.gy[g]) * f
        h = self.gh[g] + (self.gh[g + 1] - self.gh[g]) * f
        lat = np.asarray(lateral, dtype=np.float64)
        return x - lat * np.sin(h), y + lat * np.cos(h), h

    def polyline(self, lane: int) -> np.ndarray:
        """The lane's sampled centre line (n, 2)."""
        a, b = self.offsets[lane], self.offsets[lane + 1]
        return np.stack([self.gx[a:b], self.gy[a:b]], axis=1)

    # ---------------------------------------------------------------- spatial queries
    def _build_grid(self) -> None:
        cx = np.floor(self.gx / self.cell).astype(np.int64)
        cy = np.floor(self.gy / self.cell).astype(np.int64)
        self._cx0, self._cy0 = int(cx.min()) - 1, int(cy.min()) - 1
        self._ncx = int(cx.max()) - self._cx0 + 2
        self._ncy = int(cy.max()) - self._cy0 + 2
        key = (cx - self._cx0) * self._ncy + (cy - self._cy0)
        order = np.argsort(key, kind="stable")
        keys_sorted = key[order]
        uniq, starts = np.unique(keys_sorted, return_index=True)
        bounds = np.append(starts, len(order))
        own: dict[int, np.ndarray] = {
            int(k): order[bounds[i] : bounds[i + 1]] for i, k in enumerate(uniq)
        }
        # Each cell stores the samples of its 3×3 neighbourhood, grouped by lane, so a query reads
        # one array and reduces per lane with ``np.minimum.reduceat``.
        self._cells: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        near = set()
        for k in own:
            i, j = divmod(k, self._ncy)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    near.add((i + di) * self._ncy + (j + dj))
        for k in near:
            i, j = divmod(k, self._ncy)
            parts = [
                own[kk]
                for di in (-1, 0, 1)
                for dj in (-1, 0, 1)
                if (kk := (i + di) * self._ncy + (j + dj)) in own
            ]
            idx = np.concatenate(parts)
            idx = idx[np.lexsort((idx, self.glane[idx]))]
            lanes = self.glane[idx]
            starts = np.flatnonzero(np.r_[True, lanes[1:] != lanes[:-1]])
            self._cells[k] = (idx, starts, lanes[starts])

    def locate(self, x: float, y: float, max_lateral: float = 3.0) -> list[LaneHit]:
        """Lanes whose centre line passes within ``max_lateral`` of a world point.

        Only points within the lane's length (±1 sample) are reported; the list is ordered by
        increasing ``|lateral|``.
        """
        cx = math.floor(x / self.cell) - self._cx0
        cy = math.floor(y / self.cell) - self._cy0
        cell = self._cells.get(cx * self._ncy + cy)
        if cell is None:
            return []
        idx, starts, lanes = cell
        dx = self.gx[idx] - x
        dy = self.gy[idx] - y
        d2 = dx * dx + dy * dy
        gmin = np.minimum.reduceat(d2, starts)
        hits: list[LaneHit] = []
        limit = (max_lateral + _LOCATE_SEARCH_MARGIN) ** 2
        ends = np.append(starts[1:], len(idx))
        for g in np.flatnonzero(gmin <= limit):
            a, b = starts[g], ends[g]
            k = a + int(np.argmin(d2[a:b]))
            gi = int(idx[k])
            h = float(self.gh[gi])
            ch, sh = math.cos(h), math.sin(h)
            px, py = -float(dx[k]), -float(dy[k])  # point minus sample
            s = float(self.gs[gi]) + px * ch + py * sh
            lat = -px * sh + py * ch
            lane = int(lanes[g])
            if (
                abs(lat) <= max_lateral
                and -self.step[lane] <= s <= self.length[lane] + self.step[lane]
            ):
                hits.append(LaneHit(lane, s, lat, h))
        hits.sort(key=lambda hit: abs(hit.lateral))
        return hits
