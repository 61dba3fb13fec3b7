"""Traffic health: 10 simulated minutes of town05-like at default density.

Background traffic is simulated around a fixed point (the town centre, or ``--focus-junction``)
while the ego is parked off the road, so the numbers describe the traffic model alone. Prints
vehicle–vehicle crashes per simulated minute (target < 1), reversing events (target 0), red-light
runs by background vehicles, pedestrians hit by background vehicles, and the median background
speed at the end (> 0 means no gridlock). The last line is one JSON object.

Usage: ``python benchmarks/traffic_health.py [--minutes 10] [--seeds 0 1 2] [--density D]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from dataclasses import replace

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pcsg_bench.envs.towns import get_town
from pcsg_bench.envs.world import World, WorldConfig


def run(seed: int, minutes: float, density: float | None, town_name: str) -> dict:
    town = get_town(town_name)
    cfg = WorldConfig()
    if density is not None:
        cfg = replace(cfg, traffic=replace(cfg.traffic, vehicle_density=density))
    world = World(town, cfg, seed=seed)
    world.spawn_ego(town.road_lanes()[0], 5.0)
    x0, y0, x1, y1 = town.bounds
    world.ego.position[:] = (x0 + 1.0, y0 + 1.0)  # parked off the map
    world.ego_lane_hits = []
    world.focus = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
    world.populate()
    steps = int(minutes * 60.0 / world.dt)
    counts = []
    t0 = time.perf_counter()
    for _ in range(steps):
        world.step((0.0, 0.0, 1.0))
        counts.append(len(world.traffic.vehicles))
    wall = time.perf_counter() - t0
    speeds = sorted(v.speed for v in world.traffic.vehicles)
    return {
        "seed": seed,
        "crashes": world.background_crashes,
        "crashes_per_min": world.background_crashes / minutes,
        "reverse_events": world.traffic.reverse_events,
        "red_light_runs": world.traffic.red_light_runs,
        "pedestrians_hit": world.pedestrian_hits_by_traffic,
        "median_speed_end": statistics.median(speeds) if speeds else math.nan,
        "mean_vehicles": sum(counts) / len(counts),
        "steps_per_s": steps / wall,
        "crash_log": [(round(t, 1), a, b) for t, a, b in world.crash_log[:5]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--minutes", type=float, default=10.0, help="simulated minutes per seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="world seeds")
    parser.add_argument(
        "--density", type=float, default=None, help="vehicles per lane-km (default: the env's)"
    )
    parser.add_argument("--town", default="town05-like", help="town name")
    args = parser.parse_args()
    results = [run(s, args.minutes, args.density, args.town) for s in args.seeds]
    for r in results:
        print(
            f"seed {r['seed']}: {r['crashes']} crashes ({r['crashes_per_min']:.2f}/min), reversing {r['reverse_events']}, "
            f"red-light runs {r['red_light_runs']}, pedestrians hit {r['pedestrians_hit']}, "
            f"median speed at the end {r['median_speed_end']:.2f} m/s, {r['mean_vehicles']:.0f} vehicles, "
            f"{r['steps_per_s']:.0f} steps/s"
        )
        for crash in r["crash_log"]:
            print("   crash:", crash)
    total_min = args.minutes * len(results)
    print(
        json.dumps(
            {
                "town": args.town,
                "simulated_minutes": total_min,
                "crashes_per_min": round(sum(r["crashes"] for r in results) / total_min, 3),
                "reverse_events": sum(r["reverse_events"] for r in results),
                "red_light_runs": sum(r["red_light_runs"] for r in results),
                "pedestrians_hit": sum(r["pedestrians_hit"] for r in results),
                "median_speed_end": round(
                    statistics.median(r["median_speed_end"] for r in results), 2
                ),
                "mean_vehicles": round(statistics.mean(r["mean_vehicles"] for r in results), 1),
            }
        )
    )


if __name__ == "__main__":
    main()
