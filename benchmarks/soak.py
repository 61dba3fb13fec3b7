"""Soak test: PCSGUrban-v0 for hundreds of thousands of steps, counting exceptions and RSS growth.

Two phases, each on its own ``gym.make`` env of the ``training`` suite: without sensors and with
``sensors="small"``. Actions are random (uniform over a box a little larger than the action
space, so clipping is exercised); every route end and, at random, a running route is followed
by a reset on a random route with a random seed. The warm-up builds every town of the suite (a
bounded per-process cache) before its steps. Exceptions are counted (expected: 0) and the env
is reset after one. RSS is read after a warm-up and at the end (growth expected < 50 MB); the
steps/s are indicative only on a shared machine. The last line is one JSON object.

Usage: ``python benchmarks/soak.py [--steps 500000] [--sensor-steps 100000] [--warmup 10000]``
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import sys
import time
from dataclasses import asdict, dataclass

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import gymnasium as gym
import numpy as np

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.road.towns import get_town

SUITE = "training"
MAX_RSS_GROWTH_MB = 50.0  # [MB] the acceptance bound on RSS growth after the warm-up
RESET_PROBABILITY = 1 / 2000  # per step: reset a running route at random (besides its end)
ACTION_LOW = np.array([-1.5, -0.5, -0.5])  # random actions overshoot the box to test clipping
ACTION_HIGH = np.array([1.5, 1.5, 1.5])
PROGRESS_EVERY = 50_000  # [steps] between progress lines
MAX_ERRORS_SHOWN = 5


@dataclass(frozen=True)
class PhaseResult:
    """One phase of the soak.

    Attributes:
        sensors: The sensor preset (``None``: measurements only).
        steps: Env steps taken.
        resets: Resets (route ends, random resets and the first one).
        route_ends: Routes that ended (terminated or truncated).
        exceptions: Exceptions raised by ``step`` or ``reset`` (expected 0).
        errors: The first few exception texts.
        rss_start_mb: Resident memory after the warm-up [MB].
        rss_end_mb: Resident memory at the end [MB].
        rss_growth_mb: ``rss_end_mb - rss_start_mb`` [MB].
        steps_per_s: Steps per wall-clock second, resets included [1/s].
    """

    sensors: str | None
    steps: int
    resets: int
    route_ends: int
    exceptions: int
    errors: list[str]
    rss_start_mb: float
    rss_end_mb: float
    rss_growth_mb: float
    steps_per_s: float


def rss_mb() -> float:
    """The process's current resident memory [MB] (peak RSS where /proc is missing)."""
    gc.collect()
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def soak(sensors: str | None, steps: int, warmup: int, seed: int) -> PhaseResult:
    """Run one phase: ``steps`` random steps (RSS start read after ``warmup`` of them)."""
    rng = np.random.default_rng(seed)
    env = gym.make("PCSGUrban-v0", suite=SUITE, sensors=sensors)
    suite = env.unwrapped.suite
    n_routes = len(suite.routes)
    # Towns and their sensor scenes are cached per process (bounded): a reset on one route of
    # every town fills those caches as part of the warm-up, so the RSS start sees them.
    first_route = {}
    for i, spec in enumerate(suite.routes):
        first_route.setdefault(spec.town, i)
    for town, index in first_route.items():
        get_town(town)
        env.reset(seed=0, options={"route": index})
    errors: list[str] = []
    resets = route_ends = exceptions = 0

    def reset() -> None:
        nonlocal resets
        options = {"route": int(rng.integers(n_routes))}
        env.reset(seed=int(rng.integers(2**32)), options=options)
        resets += 1

    reset()
    rss_start = rss_mb()
    t0 = time.perf_counter()
    for step in range(1, steps + 1):
        try:
            _, _, term, trunc, _ = env.step(rng.uniform(ACTION_LOW, ACTION_HIGH))
            route_ends += term or trunc
            if term or trunc or rng.random() < RESET_PROBABILITY:
                reset()
        except Exception as exc:  # counted, not fatal: the soak measures how often this happens
            exceptions += 1
            if len(errors) < MAX_ERRORS_SHOWN:
                errors.append(f"step {step}: {type(exc).__name__}: {exc}")
            reset()
        if step == warmup:
            rss_start = rss_mb()
        if step % PROGRESS_EVERY == 0:
            rate = step / (time.perf_counter() - t0)
            print(
                f"[{sensors}] {step}/{steps} steps, {exceptions} exceptions, "
                f"RSS {rss_mb():.1f} MB, {rate:.0f} steps/s",
                flush=True,
            )
    elapsed = time.perf_counter() - t0
    rss_end = rss_mb()  # before close(): the live env's memory is what must stay bounded
    env.close()
    return PhaseResult(
        sensors=sensors,
        steps=steps,
        resets=resets,
        route_ends=route_ends,
        exceptions=exceptions,
        errors=errors,
        rss_start_mb=round(rss_start, 1),
        rss_end_mb=round(rss_end, 1),
        rss_growth_mb=round(rss_end - rss_start, 1),
        steps_per_s=round(steps / elapsed, 1),
    )


def main(argv: list[str] | None = None) -> int:
    """Run both phases and print the JSON summary; exit 1 if a bound is broken."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500_000, help="steps without sensors")
    ap.add_argument("--sensor-steps", type=int, default=100_000, help="steps with sensors='small'")
    ap.add_argument("--warmup", type=int, default=10_000, help="steps before the RSS start")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    phases = []
    for sensors, steps in ((None, args.steps), ("small", args.sensor_steps)):
        if steps > 0:
            phases.append(soak(sensors, steps, min(args.warmup, steps), args.seed))
    exceptions = sum(p.exceptions for p in phases)
    growth = max((p.rss_growth_mb for p in phases), default=0.0)
    ok = exceptions == 0 and growth < MAX_RSS_GROWTH_MB
    summary = {
        "benchmark": "soak",
        "suite": SUITE,
        "warmup": args.warmup,
        "exceptions": exceptions,
        "max_rss_growth_mb": growth,
        "ok": ok,
        "phases": [asdict(p) for p in phases],
    }
    print(json.dumps(summary), flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
