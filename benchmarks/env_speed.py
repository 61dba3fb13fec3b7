"""Env speed: PCSGUrban-v0 in town05-like against highway-env's intersection-v0, same process.

Ours: the held-out town at default density (background vehicles within 300 m of the ego,
pedestrians within 120 m, every signal and criterion live), the ego driven along long random
routes by a route follower. Baseline: ``intersection-v0`` at 10 Hz simulation and policy with its
default (Kinematics) observation and random actions. Blocks of both are interleaved and the
medians compared, so machine noise affects both alike. The last line is one JSON object.

With ``--lb1`` the routes run as the evaluation suites do (benchmark version 3): LB1.0's
scenarios placed on them and LB1.0's background (6.91 vehicles per km of lane, no pedestrians).

Usage: ``python benchmarks/env_speed.py [--steps 1500] [--repeats 3] [--lb1]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import gymnasium as gym
import highway_env  # noqa: F401
import numpy as np

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.routes import RouteSpec
from pcsg_bench.envs.suites import RouteSuite, register_suite
from pcsg_bench.envs.suites.suite import LB1_BACKGROUND

SUITE = "bench-town05-long-random"


def register_bench_suite(lb1: bool = False) -> None:
    specs = tuple(
        RouteSpec(f"bench/{i}", "town05-like", seed=900 + i, min_length=1000.0, max_length=2000.0)
        for i in range(6)
    )
    extra = {"with_scenarios": True, "background": LB1_BACKGROUND} if lb1 else {}
    register_suite(
        RouteSuite(SUITE, "long random routes in town05-like (benchmarks)", specs, **extra),
        overwrite=True,
    )


def run_ours(env, agent, steps: int, state: dict) -> tuple[float, list[int], list[int]]:
    obs = state.get("obs")
    vehicles, peds = [], []
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(agent.act(obs))
        if term or trunc:
            state["seed"] += 1
            obs, _ = env.reset(seed=state["seed"])
            agent.bind(env.unwrapped)
        vehicles.append(len(env.unwrapped.world.traffic.vehicles))
        peds.append(len(env.unwrapped.world.pedestrians.peds))
    state["obs"] = obs
    return steps / (time.perf_counter() - t0), vehicles, peds


def run_baseline(env, steps: int) -> tuple[float, list[int]]:
    counts = []
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        counts.append(len(env.unwrapped.road.vehicles))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0), counts


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=1500, help="env steps per timed block")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved blocks of each env")
    parser.add_argument(
        "--lb1", action="store_true", help="LB1.0's scenarios and background (benchmark v3)"
    )
    args = parser.parse_args()
    register_bench_suite(args.lb1)
    ours = gym.make("PCSGUrban-v0", suite=SUITE)
    state = {"seed": 0}
    state["obs"], _ = ours.reset(seed=0)
    agent = RouteFollower(8.0)
    agent.bind(ours.unwrapped)
    base = gym.make("intersection-v0", config={"simulation_frequency": 10, "policy_frequency": 10})
    base.reset(seed=0)
    base.action_space.seed(0)
    run_ours(ours, agent, 100, state)  # warm-up (town build, caches)
    run_baseline(base, 100)
    ours_rates, base_rates, veh, peds, base_veh = [], [], [], [], []
    for _ in range(args.repeats):
        r, v, p = run_ours(ours, agent, args.steps, state)
        ours_rates.append(r)
        veh += v
        peds += p
        r, b = run_baseline(base, args.steps)
        base_rates.append(r)
        base_veh += b
        print(
            f"block: ours {ours_rates[-1]:.0f} steps/s, intersection-v0 {base_rates[-1]:.0f} steps/s"
        )
    ours_sps = statistics.median(ours_rates)
    base_sps = statistics.median(base_rates)
    print(
        json.dumps(
            {
                "ours_steps_per_s": round(ours_sps, 1),
                "baseline_steps_per_s": round(base_sps, 1),
                "ratio": round(ours_sps / base_sps, 2),
                "ours_mean_vehicles": round(float(np.mean(veh)), 1),
                "ours_mean_pedestrians": round(float(np.mean(peds)), 1),
                "baseline_mean_vehicles": round(float(np.mean(base_veh)), 1),
                "steps_per_block": args.steps,
                "repeats": args.repeats,
            }
        )
    )


if __name__ == "__main__":
    main()
