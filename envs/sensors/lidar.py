"""The rotating LiDAR and its TransFuser BEV pseudo-image (``lidar_bev``).

Sensor model (defaults after the 64-channel LiDAR TransFuser records with in CARLA: 64 channels,
upper FOV +10°, lower FOV -30°, 85 m range, 600 000 points/s at a 10 Hz rotation, mounted 1.3 m
ahead of the vehicle centre at 2.5 m height): one full rotation per env step (10 Hz), channel
elevations evenly spaced from ``lower_fov_deg`` to ``upper_fov_deg``, azimuths every
``azimuth_resolution_deg`` (600 000 / 10 / 64 = 937.5 per channel, i.e. 0.384°). Each ray returns
the first surface it meets: the ground plane (z = 0) or a solid
(:class:`~pcsg_bench.envs.sensors.scene.Solids`: vehicles, cyclists, pedestrians, obstacles,
parked cars, buildings, poles including signal poles and sign posts; each a vertical box prism
with a height), with occlusion; nothing beyond ``range`` returns. Optional Gaussian range noise
(``range_noise_std``, off by default) is drawn from a generator seeded by ``noise_seed`` and the
simulated time, so scans stay deterministic. The LiDAR has no notion of colour: signal states and
signs never reach it.

How the rays are cast: per azimuth, one 2-D ray is intersected with every footprint in reach
(:func:`~pcsg_bench.envs.sensors.scene.cast_footprints`); sorted near to far, solid *k* is hit by
exactly the channels with ``tan(elevation)`` in ``[L_k, U_k]`` (``L_k``: the ray must not have hit
the ground before the solid; ``U_k``: it must pass below the top at the entry, or below the roof
before the exit). Nearer solids have smaller ``L``, so a farther solid only keeps the channels
above the running maximum of the nearer solids' upper channel indices: exact occlusion, vectorised
over azimuths.

``lidar_bev`` (TransFuser's 2022 pseudo-image): a ``(2, Hb, Wb)`` float32 histogram of the points
in the ego frame (x forward, y left, origin at the rear-axle centre on the ground) over
``x in [0, Hb/ppm)`` (32 m ahead) and ``y in [-Wb/(2 ppm), Wb/(2 ppm))`` (±16 m). Row 0 is the
farthest ahead, column 0 the farthest left: cell ``(r, c)`` holds the points with
``floor((32 - x)·ppm) = r`` and ``floor((16 - y)·ppm) = c``. Channel 0 counts the points at or
below ``split_height`` above the ground (the ground itself), channel 1 those above; counts are
clipped at ``max_per_cell`` (5) and divided by it. Only the azimuths whose rays can end inside the
window are cast, and because ground returns are fixed in the ego frame their histogram is
precomputed: a frame only casts the rays that solids block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pcsg_bench.envs.sensors.scene import SceneFrame, Solids, cast_footprints

__all__ = ["Lidar", "LidarConfig"]

# [m] grid step of the points sampled over the BEV window to find the azimuths that can end in it.
_WINDOW_SAMPLE_STEP = 0.05


@dataclass(frozen=True)
class LidarConfig:
    """The simulated LiDAR and its BEV pseudo-image.

    Attributes:
        channels: Number of laser channels [-] (TransFuser: 64).
        upper_fov_deg: Elevation of the highest channel [deg] (TransFuser: +10).
        lower_fov_deg: Elevation of the lowest channel [deg] (TransFuser: -30).
        azimuth_resolution_deg: Angle between two firings of a channel [deg] (TransFuser:
            600 000 points/s at 10 Hz over 64 channels = 0.384°).
        range: Maximum range (horizontal distance) [m] (TransFuser: 85).
        forward_offset: Mount ahead of the ego's footprint centre [m] (TransFuser: 1.3).
        height: Mount height above the ground [m] (TransFuser: 2.5).
        range_noise_std: Standard deviation of Gaussian range noise [m] (0 = off).
        noise_seed: Seed of the range noise (combined with the simulated time) [-].
        split_height: BEV height split above the ground [m]: points at or below go to channel 0
            (TransFuser 2022: 0.2 m).
        max_per_cell: BEV counts are clipped at this value, then divided by it [-] (5).
        max_layers: Nearest solids considered per azimuth [-].
    """

    channels: int = 64
    upper_fov_deg: float = 10.0
    lower_fov_deg: float = -30.0
    azimuth_resolution_deg: float = 0.384
    range: float = 85.0
    forward_offset: float = 1.3
    height: float = 2.5
    range_noise_std: float = 0.0
    noise_seed: int = 0
    split_height: float = 0.2
    max_per_cell: int = 5
    max_layers: int = 8

    def __post_init__(self) -> None:
        if self.channels < 1:
            raise ValueError("LidarConfig.channels must be >= 1")
        if not -90.0 < self.lower_fov_deg < self.upper_fov_deg < 90.0:
            raise ValueError("LidarConfig needs -90 < lower_fov_deg < upper_fov_deg < 90 [deg]")
        if not 0.01 <= self.azimuth_resolution_deg <= 10.0:
            raise ValueError("LidarConfig.azimuth_resolution_deg must be in [0.01, 10] deg")
        if self.range <= 0 or self.height <= 0:
            raise ValueError("LidarConfig.range and height must be positive")
        if self.range_noise_std < 0:
            raise ValueError("LidarConfig.range_noise_std must be >= 0")
        if self.max_per_cell < 1 or self.max_layers < 1:
            raise ValueError("LidarConfig.max_per_cell and max_layers must be >= 1")


@dataclass(frozen=True)
class _ChannelRuns:
    """Runs of consecutive channels hitting one solid, per azimuth (see :meth:`Lidar._runs`).

    Attributes:
        azimuth: (R,) azimuth index of each run.
        layer: (R,) sorted layer (nearest solid first) of each run.
        start: (R,) first channel of each run.
        end: (R,) one past its last channel.
        t_in: (A, K) horizontal distance where each azimuth's ray enters each layer [m].
        height: (A, K) height of each layer's solid [m].
    """

    azimuth: np.ndarray
    layer: np.ndarray
    start: np.ndarray
    end: np.ndarray
    t_in: np.ndarray
    height: np.ndarray


@dataclass(frozen=True)
class _BevGeometry:
    """What the BEV window fixes for one mount and ego size (cached per key).

    Attributes:
        azimuths: Azimuths whose rays can end inside the window [rad].
        ground_bins: (A, C) BEV bin of each ray's ground return (the dump bin when outside).
        ground_counts: Point count of every bin from the ground returns alone.
        ground_hist: Those counts clipped and normalised (the image without solids).
        exit_range: (A,) distance from the LiDAR to the window's edge along each azimuth [m].
        ground_channels: (A,) channels whose ground return lies before the window's edge.
    """

    azimuths: np.ndarray
    ground_bins: np.ndarray
    ground_counts: np.ndarray
    ground_hist: np.ndarray
    exit_range: np.ndarray
    ground_channels: np.ndarray


class Lidar:
    """Ray-cast LiDAR with the TransFuser BEV pseudo-image (see the module docstring).

    Args:
        config: Sensor parameters.
        bev_size: Side of the square BEV grid [cells].
        bev_px_per_m: BEV resolution [cells/m].
    """

    def __init__(self, config: LidarConfig | None, bev_size: int, bev_px_per_m: float) -> None:
        if bev_size <= 0 or bev_px_per_m <= 0:
            raise ValueError("Lidar needs a positive bev_size and bev_px_per_m")
        self.config = config or LidarConfig()
        cfg = self.config
        self.bev_size = int(bev_size)
        self.ppm = float(bev_px_per_m)
        self.extent = self.bev_size / self.ppm  # metres ahead; ±extent/2 across
        self.elevations = np.radians(
            np.linspace(cfg.lower_fov_deg, cfg.upper_fov_deg, cfg.channels)
        )
        self.tan_el = np.tan(self.elevations)
        n_az = max(1, round(360.0 / cfg.azimuth_resolution_deg))
        # Azimuths in (-pi, pi], 0 = straight ahead, positive to the left.
        k = np.arange(n_az)
        az = k * (2.0 * math.pi / n_az)
        self.azimuths = np.where(az > math.pi, az - 2.0 * math.pi, az)
        self._bev_cache: dict[tuple[float, float, float, float], _BevGeometry] = {}

    def mount(self, rear_axle_offset: float) -> tuple[float, float, float]:
        """LiDAR position in the ego frame (x, y, z) [m] for a rear-axle offset."""
        return (rear_axle_offset + self.config.forward_offset, 0.0, self.config.height)

    # ------------------------------------------------------------------ ray casting
    def _runs(self, solids: Solids, xl: float, az: np.ndarray) -> _ChannelRuns:
        """Visible channel runs per azimuth and the sorted hit arrays."""
        cfg = self.config
        hl = cfg.height
        n = len(solids)
        dirs = np.stack([np.cos(az), np.sin(az)], axis=1)
        hits = cast_footprints((xl, 0.0), dirs, solids, cfg.range)
        t_in = hits.t_in
        K = int(max(min(np.isfinite(t_in).sum(axis=1).max(), cfg.max_layers), 1))
        if n > K:
            part = np.argpartition(t_in, K - 1, axis=1)[:, :K]
            order = np.argsort(np.take_along_axis(t_in, part, axis=1), axis=1)
            idx = np.take_along_axis(part, order, axis=1)
        else:
            idx = np.argsort(t_in, axis=1)
        tin = np.take_along_axis(t_in, idx, axis=1)
        hit = np.isfinite(tin)
        tout = np.where(hit, np.take_along_axis(hits.t_out, idx, axis=1), np.inf)
        h = solids.height[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            lower = np.where(tin > 0, -hl / tin, -np.inf)
            upper = np.where(h < hl, (h - hl) / tout, np.where(tin > 0, (h - hl) / tin, np.inf))
        lower[~hit] = np.inf
        upper[~hit] = -np.inf
        c_lo = np.searchsorted(self.tan_el, lower, side="left")
        c_hi = np.searchsorted(self.tan_el, upper, side="right")
        prev = np.zeros_like(c_hi)
        if K > 1:
            prev[:, 1:] = np.maximum.accumulate(c_hi, axis=1)[:, :-1]
        start = np.maximum(c_lo, prev)
        ok = start < c_hi
        a_idx, k_idx = np.nonzero(ok)
        return _ChannelRuns(a_idx, k_idx, start[ok], c_hi[ok], tin, h)

    def _solid_points(self, a, c, k, tin, h):
        """Range and height of the solid returns of rays (a, c) hitting sorted slot k."""
        hl = self.config.height
        t = self.tan_el[c]
        d = tin[a, k]
        z = hl + d * t
        hh = h[a, k]
        roof = z > hh
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(roof, (hh - hl) / t, d)
        z = np.where(roof, hh, z)
        return d, z

    def _expand(self, a_idx, k_idx, start, end):
        """Every ray of every run: (a, c, k) arrays."""
        counts = np.maximum(end - start, 0)
        total = int(counts.sum())
        if total == 0:
            e = np.zeros(0, np.int64)
            return e, e, e
        run = np.repeat(np.arange(len(counts)), counts)
        offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        return a_idx[run], start[run] + offsets, k_idx[run]

    def _ground_range(self) -> np.ndarray:
        """Horizontal distance of each channel's ground return (inf when it never hits)."""
        with np.errstate(divide="ignore"):
            d = np.where(self.tan_el < 0, -self.config.height / self.tan_el, np.inf)
        d[d > self.config.range] = np.inf
        return d

    def _noise(self, frame: SceneFrame, size: int) -> np.ndarray:
        seed = [self.config.noise_seed, round(frame.time * 1000.0) % (2**32)]
        return np.random.default_rng(seed).normal(0.0, self.config.range_noise_std, size)

    def _all_returns(self, frame: SceneFrame, solids: Solids, xl: float, az: np.ndarray):
        """(a, c, d, z) of every returning ray at azimuths ``az`` (noise applied)."""
        A, C = len(az), len(self.tan_el)
        d = np.broadcast_to(self._ground_range()[None, :], (A, C)).copy()
        z = np.zeros((A, C))
        if len(solids):
            runs = self._runs(solids, xl, az)
            a, c, k = self._expand(runs.azimuth, runs.layer, runs.start, runs.end)
            ds, zs = self._solid_points(a, c, k, runs.t_in, runs.height)
            d[a, c] = ds
            z[a, c] = zs
        a, c = np.nonzero(d <= self.config.range)
        dd = d[a, c]
        if self.config.range_noise_std > 0:
            dd = np.maximum(dd + self._noise(frame, len(dd)), 0.0)
        return a, c, dd, z[a, c]

    # ---------------------------------------------------------------------- outputs
    def point_cloud(self, frame: SceneFrame, local: Solids) -> np.ndarray:
        """A full 360° sweep as an (N, 3) float32 point cloud in the ego frame [m].

        Args:
            frame: The step's scene.
            local: Every solid in the ego frame.
        """
        xl, _, _ = self.mount(frame.rear_axle_offset)
        R = local.radius
        keep = np.hypot(local.x - xl, local.y) - R < self.config.range
        solids = local.take(np.flatnonzero(keep))
        a, _c, d, z = self._all_returns(frame, solids, xl, self.azimuths)
        az = self.azimuths[a]
        pts = np.stack([xl + d * np.cos(az), d * np.sin(az), z], axis=1)
        return pts.astype(np.float32)

    def bev(self, frame: SceneFrame, local: Solids) -> np.ndarray:
        """The ``lidar_bev`` pseudo-image (2, Hb, Wb) float32 in [0, 1] (module docstring)."""
        cfg = self.config
        xl, _, _ = self.mount(frame.rear_axle_offset)
        ego = frame.world.ego
        geo = self._bev_geometry(xl, 0.5 * ego.LENGTH, 0.5 * ego.WIDTH, frame.rear_axle_offset)
        az = geo.azimuths
        ext, half = self.extent, 0.5 * self.extent
        R = local.radius
        keep = (local.x + R > 0.0) & (local.x - R < ext) & (np.abs(local.y) - R < half)
        solids = local.take(np.flatnonzero(keep))
        n = self.bev_size
        n_cells = 2 * n * n
        if cfg.range_noise_std > 0:
            a, _c, d, z = self._all_returns(frame, solids, xl, az)
            counts = np.bincount(self._bins(xl, az[a], d, z), minlength=n_cells + 1)[:n_cells]
            hist = np.minimum(counts, cfg.max_per_cell).astype(np.float32)
            return (hist / float(cfg.max_per_cell)).reshape(2, n, n)
        hist = geo.ground_hist.copy()
        if len(solids):
            counts = geo.ground_counts.copy()
            idx, weights = self._blocked_changes(geo, solids, xl, az)
            if len(idx):
                np.add.at(counts, idx, weights)
                hist[idx] = np.minimum(counts[idx], cfg.max_per_cell) / float(cfg.max_per_cell)
        return hist[:n_cells].reshape(2, n, n)

    def _blocked_changes(
        self, geo: _BevGeometry, solids: Solids, xl: float, az: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Histogram bins and count changes caused by the solids (blocked rays, new returns).

        A run of channels hitting a solid's side lands in one cell (same horizontal range), so
        its returns are counted per run: the channels at or below the split height analytically,
        the rest above. Only roof returns (solids lower than the LiDAR) are counted per ray.
        """
        cfg = self.config
        hl = cfg.height
        n = self.bev_size
        n_cells = 2 * n * n
        runs = self._runs(solids, xl, az)
        a_idx, k_idx, start, end = runs.azimuth, runs.layer, runs.start, runs.end
        tin, h = runs.t_in, runs.height
        # Blocked rays lose the ground return they had inside the window.
        lost_end = np.minimum(end, geo.ground_channels[a_idx])
        la, lc, _ = self._expand(a_idx, k_idx, start, lost_end)
        lost = geo.ground_bins[la, lc]
        # Returns on solids entering inside the window.
        t = tin[a_idx, k_idx]
        keep = t < geo.exit_range[a_idx]
        a_r, k_r, s_r, e_r, t_r = a_idx[keep], k_idx[keep], start[keep], end[keep], t[keep]
        h_r = h[a_r, k_r]
        with np.errstate(divide="ignore", invalid="ignore"):
            face_top = np.where(t_r > 0, (h_r - hl) / t_r, np.inf)
            split_tan = np.where(t_r > 0, (cfg.split_height - hl) / t_r, -np.inf)
        face_end = np.where(h_r >= hl, e_r, np.searchsorted(self.tan_el, face_top, side="right"))
        face_end = np.clip(face_end, s_r, e_r)
        c_split = np.searchsorted(self.tan_el, split_tan, side="right")
        below = np.clip(np.minimum(face_end, c_split) - s_r, 0, None)
        above = face_end - s_r - below
        b0 = self._bins(xl, az[a_r], t_r, np.full(len(t_r), -np.inf))
        b1 = np.where(b0 < n_cells, b0 + n * n, b0)
        ra, rc, rk = self._expand(a_r, k_r, face_end, e_r)
        d, z = self._solid_points(ra, rc, rk, tin, h)
        roof = self._bins(xl, az[ra], d, z)
        idx = np.concatenate([lost, b0, b1, roof])
        weights = np.concatenate(
            [np.full(len(lost), -1, np.int64), below, above, np.ones(len(roof), np.int64)]
        )
        return idx, weights

    def _bins(self, xl: float, az: np.ndarray, d: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Flat BEV bin of each point; ``2·Hb·Wb`` (a dump bin) outside the window."""
        n = self.bev_size
        with np.errstate(invalid="ignore"):
            x = xl + d * np.cos(az)
            y = d * np.sin(az)
        row = np.floor((self.extent - x) * self.ppm)
        col = np.floor((0.5 * self.extent - y) * self.ppm)
        inside = (row >= 0) & (row < n) & (col >= 0) & (col < n) & np.isfinite(d)
        ch = (z > self.config.split_height).astype(np.int64)
        flat = (
            ch * n * n
            + np.where(inside, row, 0).astype(np.int64) * n
            + np.where(inside, col, 0).astype(np.int64)
        )
        return np.where(inside, flat, 2 * n * n)

    def _bev_geometry(
        self, xl: float, half_length: float, half_width: float, rear: float
    ) -> _BevGeometry:
        """Azimuths that can end in the window and the fixed ground histogram (cached)."""
        key = (xl, half_length, half_width, rear)
        geo = self._bev_cache.get(key)
        if geo is not None:
            return geo
        # A ray can end in the window only outside the ego's own footprint: the widest such
        # azimuth bounds the cast (points beside the ego's rear half need rear azimuths).
        step = _WINDOW_SAMPLE_STEP
        gx, gy = np.meshgrid(
            np.arange(0.0, self.extent, step),
            np.arange(-0.5 * self.extent, 0.5 * self.extent, step),
        )
        cx = rear  # footprint centre in the ego frame
        outside = (np.abs(gx - cx) > half_length) | (np.abs(gy) > half_width)
        ang = np.abs(np.arctan2(gy[outside], gx[outside] - xl))
        a_max = float(ang.max()) + math.radians(self.config.azimuth_resolution_deg)
        az = self.azimuths[np.abs(self.azimuths) <= a_max]
        d = np.broadcast_to(self._ground_range()[None, :], (len(az), len(self.tan_el)))
        z = np.zeros_like(d)
        bins = self._bins(xl, np.broadcast_to(az[:, None], d.shape), d, z)
        n_cells = 2 * self.bev_size * self.bev_size
        # The dump bin (index n_cells) collects points outside the window.
        counts = np.bincount(bins.ravel(), minlength=n_cells + 1).astype(np.int64)
        hist = np.minimum(counts, self.config.max_per_cell).astype(np.float32)
        hist /= float(self.config.max_per_cell)
        # Distance from the LiDAR to the window's edge along each azimuth (the window is convex
        # and contains the LiDAR), and the channels whose ground return lies before it.
        ca, sa = np.cos(az), np.sin(az)
        with np.errstate(divide="ignore"):
            tx = np.where(ca > 0, (self.extent - xl) / ca, np.where(ca < 0, -xl / ca, np.inf))
            ty = np.where(sa != 0, 0.5 * self.extent / np.abs(sa), np.inf)
        exit_range = np.minimum(tx, ty)
        ground_channels = np.searchsorted(self._ground_range(), exit_range, side="left")
        geo = _BevGeometry(az, bins, counts, hist, exit_range, ground_channels)
        self._bev_cache[key] = geo
        return geo
