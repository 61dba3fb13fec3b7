"""Vector env speed: ``gym.make_vec("PCSGUrban-v0")`` in each vectorization mode, same process.

For each sensor setting (none, ``small``), ``num_envs`` copies on the ``training`` suite are
stepped with seeded random actions in the ``"sync"``, ``"async"`` and ``"vector_entry_point"``
modes (the last picks its backend by :func:`pcsg_bench.envs.vector_env.faster_backend`). Blocks of
the modes are interleaved so machine noise affects all alike, and the best block of each counts.
Rates are env steps/s summed over the copies; the ratios are against ``"sync"`` measured in the
same process. The last line is one JSON object.

Usage: ``python benchmarks/vector_speed.py [--envs 2] [--steps 400] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import gymnasium as gym

import pcsg_bench  # noqa: F401  (registers PCSGUrban-v0)

MODES = ("sync", "async", "vector_entry_point")
SENSORS = {"none": None, "small": "small"}
WARMUP_STEPS = 50


def rate(env: gym.vector.VectorEnv, steps: int) -> float:
    """Env steps/s (summed over the copies) of ``steps`` vector steps with random actions."""
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(env.action_space.sample())
    return steps * env.num_envs / (time.perf_counter() - t0)


def measure(sensors: str | None, num_envs: int, steps: int, repeats: int) -> dict:
    """Best-of-``repeats`` rates of every mode for one sensor setting, and the ratios to sync."""
    envs = {}
    for mode in MODES:
        env = gym.make_vec("PCSGUrban-v0", num_envs, vectorization_mode=mode, sensors=sensors)
        env.reset(seed=0)
        env.action_space.seed(0)  # the same actions: every mode does the same work
        rate(env, WARMUP_STEPS)
        envs[mode] = env
    best = dict.fromkeys(MODES, 0.0)
    for block in range(repeats):
        for mode, env in envs.items():
            best[mode] = max(best[mode], rate(env, steps))
        print(f"sensors={sensors} block {block}: " + ", ".join(f"{m} {best[m]:.1f}" for m in MODES))
    backend = envs["vector_entry_point"].unwrapped.choice.backend
    for env in envs.values():
        env.close()
    return {
        **{f"{mode}_steps_per_s": round(best[mode], 1) for mode in MODES},
        **{f"{mode}_ratio": round(best[mode] / best["sync"], 2) for mode in MODES[1:]},
        "entry_point_backend": backend,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--envs", type=int, default=2, help="copies per vector env")
    parser.add_argument("--steps", type=int, default=400, help="vector steps per timed block")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved blocks of each mode")
    args = parser.parse_args()
    results = {
        name: measure(sensors, args.envs, args.steps, args.repeats)
        for name, sensors in SENSORS.items()
    }
    print(
        json.dumps(
            {
                "num_envs": args.envs,
                "steps_per_block": args.steps,
                "repeats": args.repeats,
                "cores": len(os.sched_getaffinity(0)),
                **{f"sensors_{name}": r for name, r in results.items()},
            }
        )
    )


if __name__ == "__main__":
    main()
