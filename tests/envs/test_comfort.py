"""Bench2Drive's comfort: the Savitzky–Golay filter against known polynomials, the chunk rule
against nuPlan's bounds, and the monitor's accelerations from a scripted ego."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcsg_bench.envs.comfort import ComfortConfig, ComfortMonitor, comfort_fraction, savgol

DT = 0.1


def test_savgol_reproduces_a_quadratic_and_its_slope_everywhere_edges_included():
    t = np.arange(20) * DT
    y = 3 * t**2 - 2 * t + 1
    assert np.allclose(savgol(y, 7, 2), y, atol=1e-12)
    assert np.allclose(savgol(y, 7, 2, deriv=1, delta=DT), 6 * t - 2, atol=1e-9)
    noisy = y + np.where(np.arange(20) % 2 == 0, 0.1, -0.1)  # alternating noise is smoothed
    assert np.abs(savgol(noisy, 7, 2) - y)[3:-3].max() < 0.05
    with pytest.raises(ValueError, match="odd window"):
        savgol(y, 6, 2)


def _frames(n: int, lon: float = 0.0, lat: float = 0.0, yaw: float = 0.0):
    return np.full(n, lon), np.full(n, lat), np.full(n, yaw)


def test_each_bound_makes_a_chunk_uncomfortable():
    assert comfort_fraction(*_frames(40), DT) == 1.0
    assert comfort_fraction(*_frames(40, lon=-5.0), DT) == 0.0  # braking harder than -4.05
    assert comfort_fraction(*_frames(40, lon=2.5), DT) == 0.0  # above 2.40
    assert comfort_fraction(*_frames(40, lat=5.0), DT) == 0.0
    assert comfort_fraction(*_frames(40, yaw=1.0), DT) == 0.0  # yaw rate above 0.95 rad/s
    lon = np.zeros(40)
    lon[25:] = -3.0  # a step of 3 m/s² in 0.1 s: longitudinal jerk far above 4.13 m/s³
    assert comfort_fraction(lon, np.zeros(40), np.zeros(40), DT) == 0.5  # the second chunk


def test_chunks_of_20_frames_a_trailing_rest_dropped_a_short_route_whole():
    lon = np.zeros(50)
    lon[45:] = -6.0  # only in the trailing 10 frames: not scored
    assert comfort_fraction(lon, np.zeros(50), np.zeros(50), DT) == 1.0
    assert comfort_fraction(*_frames(12, lon=-6.0), DT) == 0.0  # one short route, one chunk
    assert comfort_fraction(*_frames(0), DT) is None
    with pytest.raises(ValueError):
        ComfortConfig(window=2, polyorder=2)


def test_the_monitor_differences_velocity_and_heading():
    """Braking at 2 m/s² along a straight line, then a circle at 5 m/s and 0.5 rad/s."""
    mon = ComfortMonitor(DT, speed=10.0, heading=0.3)
    for k in range(1, 11):
        mon.update(10.0 - 2.0 * DT * k, 0.3)
    assert np.allclose(mon.lon, -2.0) and np.allclose(mon.lat, 0.0, atol=1e-9)
    mon = ComfortMonitor(DT, speed=5.0, heading=math.pi - 0.05)
    for k in range(1, 11):  # crossing ±π on the way
        mon.update(5.0, math.pi - 0.05 + 0.5 * DT * k)
    assert np.allclose(mon.yaw_rate, 0.5)
    assert np.allclose(mon.lat, 5.0 * 0.5, rtol=0.02)  # v × yaw rate, to the left
    assert mon.fraction() == 1.0
