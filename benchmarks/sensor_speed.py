"""Sensor speed: camera, LiDAR BEV and labels per frame, and full-observation env rates.

Ours: ``PCSGUrban-v0`` in the held-out ``town05-like`` at default density, the ego driven along
long random routes by a route follower, with the full observation (``rgb``, ``lidar_bev``,
``measurements``, ``target_point``, ``command``) at the ``paper`` and ``small`` presets.
Baseline: highway-env ``intersection-v0`` at 10 Hz simulation and policy with its image
observation (``GrayscaleObservation`` 128×128, pygame rendering offscreen) and random actions.
Blocks of the three envs are interleaved and the medians compared, so machine noise affects all
alike. Everything runs on one core (OpenCV threads off). Per-frame sensor times are medians over
the frames of a drive: ``camera_ms`` (the ``rgb`` image), ``lidar_ms`` (ray casting and the
``lidar_bev`` pseudo-image), ``labels_ms`` (``SensorSuite.labels`` right after the step's
observation, as the dataset recorder calls it). The last line is one JSON object.

Usage: ``python benchmarks/sensor_speed.py [--steps 300] [--repeats 3] [--frames 200]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

# Headless pygame that really draws (``dummy`` silently returns black frames).
os.environ["SDL_VIDEODRIVER"] = "offscreen"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2
import gymnasium as gym
import highway_env  # noqa: F401
import numpy as np

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.sensors.suite import SensorSuite
from pcsg_bench.envs.suites import RouteSuite, register_suite

SUITE = "bench-sensors-town05-long-random"
BASELINE_CONFIG = {
    "simulation_frequency": 10,
    "policy_frequency": 10,
    "observation": {
        "type": "GrayscaleObservation",
        "observation_shape": (128, 128),
        "stack_size": 1,
        "weights": [0.2989, 0.5870, 0.1140],
    },
    "offscreen_rendering": True,
}


def register_bench_suite() -> None:
    specs = tuple(
        RouteSpec(f"bench/{i}", "town05-like", seed=900 + i, min_length=1000.0, max_length=2000.0)
        for i in range(6)
    )
    register_suite(
        RouteSuite(SUITE, "long random routes in town05-like (benchmarks)", specs), overwrite=True
    )


class Driver:
    """Our env with a route follower, resetting with the next seed when a route ends."""

    def __init__(self, sensors: str | None) -> None:
        self.env = gym.make("PCSGUrban-v0", suite=SUITE, sensors=sensors)
        self.seed = 0
        self.agent = RouteFollower(8.0)
        self.obs, _ = self.env.reset(seed=self.seed)
        self.agent.bind(self.env.unwrapped)

    def step(self) -> None:
        self.obs, _, term, trunc, _ = self.env.step(self.agent.act(self.obs))
        if term or trunc:
            self.seed += 1
            self.obs, _ = self.env.reset(seed=self.seed)
            self.agent.bind(self.env.unwrapped)

    def rate(self, steps: int) -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            self.step()
        return steps / (time.perf_counter() - t0)


def baseline_rate(env, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def sensor_times(frames: int) -> dict[str, float]:
    """Median per-frame times [ms] of each sensor stage at both presets along one drive."""
    drive = Driver(None)
    suites = {p: SensorSuite(p) for p in ("paper", "small")}
    times: dict[str, list[float]] = {
        f"{k}_ms_{p}": [] for p in suites for k in ("camera", "lidar", "labels")
    }
    for suite in suites.values():  # warm-up: static scene, caches
        suite.observe(drive.env.unwrapped.world)
    for _ in range(frames):
        drive.step()
        base = drive.env.unwrapped
        for p, suite in suites.items():
            frame, static, local = suite._scene(base.world)
            t0 = time.perf_counter()
            suite.camera.render(frame, static, local)
            t1 = time.perf_counter()
            suite.lidar.bev(frame, local)
            t2 = time.perf_counter()
            suite.observe(base.world)
            t3 = time.perf_counter()
            suite.labels(base.world, base.criteria)
            t4 = time.perf_counter()
            times[f"camera_ms_{p}"].append(t1 - t0)
            times[f"lidar_ms_{p}"].append(t2 - t1)
            times[f"labels_ms_{p}"].append(t4 - t3)
    return {k: round(1000.0 * statistics.median(v), 3) for k, v in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=300, help="env steps per timed block")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved blocks of each env")
    parser.add_argument("--frames", type=int, default=200, help="frames for the sensor times")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    register_bench_suite()
    figures = sensor_times(args.frames)
    paper, small = Driver("paper"), Driver("small")
    base = gym.make("intersection-v0", config=BASELINE_CONFIG)
    obs, _ = base.reset(seed=0)
    base.action_space.seed(0)
    if obs.shape != (1, 128, 128) or float(np.max(obs)) <= 0.0:
        raise RuntimeError(f"baseline image observation is blank or mis-shaped: {obs.shape}")
    for warm in (paper, small):
        warm.rate(50)
    baseline_rate(base, 50)
    rates: dict[str, list[float]] = {"paper": [], "small": [], "baseline": []}
    for _ in range(args.repeats):
        rates["paper"].append(paper.rate(args.steps))
        rates["small"].append(small.rate(args.steps))
        rates["baseline"].append(baseline_rate(base, args.steps))
        print("block: " + ", ".join(f"{k} {v[-1]:.0f} steps/s" for k, v in rates.items()))
    med = {k: statistics.median(v) for k, v in rates.items()}
    figures.update(
        {
            "steps_per_s_paper": round(med["paper"], 1),
            "steps_per_s_small": round(med["small"], 1),
            "baseline_steps_per_s": round(med["baseline"], 1),
            "ratio_paper": round(med["paper"] / med["baseline"], 2),
            "steps_per_block": args.steps,
            "repeats": args.repeats,
            "frames": args.frames,
        }
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
