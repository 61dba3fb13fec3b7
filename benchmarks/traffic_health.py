"""Traffic health: 10 simulated minutes of town05-like at default density, with S1 obstacles.

Background traffic is simulated around a fixed point (the town centre) while the ego is parked
off the road, so the numbers describe the traffic model alone. ``--obstacles`` S1 broken-down cars
(with their cones) block multi-lane road lanes within 250 m of that point. Prints vehicle–vehicle
crashes per simulated minute (target 0), reversing events (target 0), red-light runs by
background vehicles, pedestrians hit by background vehicles, the median background speed at the
end (> 0 means no gridlock), the longest time any vehicle stood behind a static obstacle (target
< 60 s: nothing waits behind one for ever) and how many gave up and were removed. The last line
is one JSON object.

Usage: ``python benchmarks/traffic_health.py [--minutes 10] [--seeds 0 1 2] [--density D]
[--obstacles 6]``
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

import numpy as np

from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios.parked_obstacle import place_broken_down_car
from pcsg_bench.envs.world import World, WorldConfig


def place_obstacles(world: World, n: int, center: tuple[float, float], seed: int) -> int:
    """S1 obstacles in the middle of ``n`` multi-lane road lanes near ``center``."""
    town, table = world.town, world.town.table
    lanes = []
    for u in town.road_lanes():
        info = town.lane_info[u]
        if (info.left is None and info.right is None) or table.length[u] < 60.0:
            continue
        x, y, _ = table.pose(u, 0.5 * table.length[u])
        if (x - center[0]) ** 2 + (y - center[1]) ** 2 < 250.0**2:
            lanes.append(u)
    rng = np.random.default_rng(seed)
    chosen = rng.choice(lanes, size=min(n, len(lanes)), replace=False) if lanes else []
    for u in chosen:
        place_broken_down_car(world, *table.pose(int(u), 0.5 * table.length[int(u)]))
    return len(chosen)


def run(seed: int, minutes: float, density: float | None, town_name: str, obstacles: int) -> dict:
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
    placed = place_obstacles(world, obstacles, world.focus, seed)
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
        "obstacles": placed,
        "max_static_wait_s": world.traffic.max_static_wait,
        "static_removals": world.traffic.static_removals,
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
    parser.add_argument("--obstacles", type=int, default=6, help="S1 obstacles near the centre")
    args = parser.parse_args()
    results = [run(s, args.minutes, args.density, args.town, args.obstacles) for s in args.seeds]
    for r in results:
        print(
            f"seed {r['seed']}: {r['crashes']} crashes ({r['crashes_per_min']:.2f}/min), reversing {r['reverse_events']}, "
            f"red-light runs {r['red_light_runs']}, pedestrians hit {r['pedestrians_hit']}, "
            f"median speed at the end {r['median_speed_end']:.2f} m/s, {r['mean_vehicles']:.0f} vehicles, "
            f"{r['steps_per_s']:.0f} steps/s, {r['obstacles']} obstacles, longest wait behind one "
            f"{r['max_static_wait_s']:.1f} s, {r['static_removals']} removed"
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
                "obstacles": sum(r["obstacles"] for r in results),
                "max_static_wait_s": round(max(r["max_static_wait_s"] for r in results), 1),
                "static_removals": sum(r["static_removals"] for r in results),
            }
        )
    )


if __name__ == "__main__":
    main()
