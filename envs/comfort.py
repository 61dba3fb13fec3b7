"""Bench2Drive's comfort ("driving smoothness"): the share of a route's 2 s stretches in which the
ego stays inside nuPlan's comfort bounds.

From Bench2Drive's ``tools/efficiency_smoothness_benchmark.py``: the route's frames (10 Hz) are cut
into chunks of 20 (a route of at most 20 frames is one chunk; a shorter trailing chunk is
dropped). In each chunk the longitudinal and lateral acceleration, the acceleration's magnitude
and the yaw rate are smoothed with a Savitzky–Golay filter (window 7, or the chunk's length if
shorter; polynomial order 2; scipy's default ``interp`` edges), the jerks are the filter's first
derivative of the smoothed magnitude and longitudinal acceleration, and the chunk is comfortable
when every sample is strictly inside every bound of :class:`ComfortConfig`. The route's comfort
is the fraction of comfortable chunks.

Two differences, both deliberate: Bench2Drive reads CARLA's acceleration vector and angular
velocity, here they come from the ego's velocity and heading differenced over the 0.1 s step;
and the yaw bounds are applied in rad/s as nuPlan states them (Bench2Drive compares CARLA's
angular velocity, which CARLA reports in deg/s, with them unconverted). Its "yaw acceleration"
check tests the smoothed yaw rate, as Bench2Drive's code does.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ComfortConfig", "ComfortMonitor", "comfort_fraction", "savgol"]


@dataclass(frozen=True)
class ComfortConfig:
    """nuPlan's comfort bounds and Bench2Drive's chunking (the defaults are theirs).

    Attributes:
        min_lon_accel: Longitudinal acceleration above this [m/s²].
        max_lon_accel: ... and below this [m/s²].
        max_abs_lat_accel: Lateral acceleration magnitude below this [m/s²].
        max_abs_jerk: Jerk of the acceleration's magnitude below this [m/s³].
        max_abs_lon_jerk: Longitudinal jerk below this [m/s³].
        max_abs_yaw_accel: The (smoothed) yaw rate below this, Bench2Drive's yaw-acceleration
            check [rad/s].
        max_abs_yaw_rate: Yaw rate below this [rad/s].
        chunk: Frames per scored stretch [-].
        window: Savitzky–Golay window [frames].
        polyorder: Savitzky–Golay polynomial order [-].
    """

    min_lon_accel: float = -4.05
    max_lon_accel: float = 2.40
    max_abs_lat_accel: float = 4.89
    max_abs_jerk: float = 8.37
    max_abs_lon_jerk: float = 4.13
    max_abs_yaw_accel: float = 1.93
    max_abs_yaw_rate: float = 0.95
    chunk: int = 20
    window: int = 7
    polyorder: int = 2

    def __post_init__(self) -> None:
        if self.chunk < 1 or self.polyorder < 0 or self.window <= self.polyorder:
            raise ValueError("ComfortConfig needs chunk >= 1 and window > polyorder >= 0")


def savgol(
    y: np.ndarray, window: int, polyorder: int, deriv: int = 0, delta: float = 1.0
) -> np.ndarray:
    """Savitzky–Golay filter of ``y`` as scipy's ``savgol_filter`` with ``mode="interp"``.

    Each output is the value (or ``deriv``-th derivative) at its sample of the least-squares
    polynomial of order ``polyorder`` through the ``window`` samples centred on it; the first and
    last ``window // 2`` outputs come from the polynomial through the first / last ``window``
    samples.

    Raises:
        ValueError: ``window`` even, larger than ``len(y)``, or not above ``polyorder``.
    """
    y = np.asarray(y, dtype=float)
    n = len(y)
    if window % 2 == 0 or window > n or window <= polyorder:
        raise ValueError(f"savgol needs an odd window <= len(y) and > polyorder, got {window}")
    weights = _savgol_weights(window, polyorder, deriv) / delta**deriv
    half = window // 2
    out = np.empty(n)
    out[half : n - half] = np.lib.stride_tricks.sliding_window_view(y, window) @ weights[half]
    out[:half] = weights[:half] @ y[:window]
    out[n - half :] = weights[window - half :] @ y[n - window :]
    return out


@functools.lru_cache(maxsize=32)
def _savgol_weights(window: int, polyorder: int, deriv: int) -> np.ndarray:
    """(window, window): row t gives the sample weights of the fitted polynomial's
    ``deriv``-th derivative at sample t of the window (unit sample spacing)."""
    positions = np.arange(window, dtype=float)
    solve = np.linalg.pinv(positions[:, None] ** np.arange(polyorder + 1)[None, :])
    basis = np.zeros((window, polyorder + 1))
    for j in range(deriv, polyorder + 1):
        basis[:, j] = math.perm(j, deriv) * positions ** (j - deriv)
    weights = basis @ solve
    weights.flags.writeable = False  # shared by every call (cached)
    return weights


def _chunk_comfortable(
    lon: np.ndarray, lat: np.ndarray, yaw_rate: np.ndarray, dt: float, cfg: ComfortConfig
) -> bool:
    window = min(cfg.window, len(lon))
    if window % 2 == 0:
        window -= 1  # scipy needs an odd window; Bench2Drive's are 7 or a chunk of 20
    if window <= cfg.polyorder:
        return True  # too short to tell (a route of a frame or two)
    mag = np.hypot(lon, lat)
    lon_s, lat_s, mag_s, yaw_s = (
        savgol(v, window, cfg.polyorder) for v in (lon, lat, mag, yaw_rate)
    )
    jerk = savgol(mag_s, window, cfg.polyorder, deriv=1, delta=dt)
    lon_jerk = savgol(lon_s, window, cfg.polyorder, deriv=1, delta=dt)
    return bool(
        np.all((lon_s > cfg.min_lon_accel) & (lon_s < cfg.max_lon_accel))
        and np.all(np.abs(lat_s) < cfg.max_abs_lat_accel)
        and np.all(np.abs(jerk) < cfg.max_abs_jerk)
        and np.all(np.abs(lon_jerk) < cfg.max_abs_lon_jerk)
        and np.all(np.abs(yaw_s) < cfg.max_abs_yaw_accel)
        and np.all(np.abs(yaw_s) < cfg.max_abs_yaw_rate)
    )


def comfort_fraction(
    lon_accel: np.ndarray,
    lat_accel: np.ndarray,
    yaw_rate: np.ndarray,
    dt: float,
    config: ComfortConfig | None = None,
) -> float | None:
    """The fraction of comfortable chunks of a route's per-frame samples; None without frames.

    Args:
        lon_accel: Longitudinal acceleration per frame [m/s²].
        lat_accel: Lateral acceleration per frame [m/s²].
        yaw_rate: Yaw rate per frame [rad/s].
        dt: Time between frames [s].
        config: Bounds and chunking.
    """
    cfg = config or ComfortConfig()
    n = len(lon_accel)
    if n == 0:
        return None
    series = [np.asarray(a, dtype=float) for a in (lon_accel, lat_accel, yaw_rate)]
    if n <= cfg.chunk:
        return 1.0 if _chunk_comfortable(*series, dt, cfg) else 0.0
    verdicts = [
        _chunk_comfortable(*(a[k : k + cfg.chunk] for a in series), dt, cfg)
        for k in range(0, n - cfg.chunk + 1, cfg.chunk)
    ]
    return sum(verdicts) / len(verdicts)


class ComfortMonitor:
    """The ego's per-step accelerations and yaw rate along a route (the velocity and heading
    differenced over each step).

    Args:
        dt: The step [s].
        speed: The ego's speed at the start [m/s].
        heading: Its heading at the start [rad].
    """

    def __init__(self, dt: float, speed: float, heading: float) -> None:
        self.dt = dt
        self._v = (speed * math.cos(heading), speed * math.sin(heading))
        self._heading = heading
        self.lon: list[float] = []
        self.lat: list[float] = []
        self.yaw_rate: list[float] = []

    def update(self, speed: float, heading: float) -> None:
        """One step: the ego's speed [m/s] and heading [rad] after it."""
        vx, vy = speed * math.cos(heading), speed * math.sin(heading)
        ax, ay = (vx - self._v[0]) / self.dt, (vy - self._v[1]) / self.dt
        c, s = math.cos(heading), math.sin(heading)
        self.lon.append(ax * c + ay * s)
        self.lat.append(-ax * s + ay * c)
        turn = (heading - self._heading + math.pi) % (2.0 * math.pi) - math.pi
        self.yaw_rate.append(turn / self.dt)
        self._v, self._heading = (vx, vy), heading

    def fraction(self, config: ComfortConfig | None = None) -> float | None:
        """:func:`comfort_fraction` of the steps so far."""
        return comfort_fraction(
            np.array(self.lon), np.array(self.lat), np.array(self.yaw_rate), self.dt, config
        )
