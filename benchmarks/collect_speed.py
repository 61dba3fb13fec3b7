"""Recording speed: frames/s of ``pcsg-bench collect`` for each sensor preset with 1 and 2 workers.

Each configuration records the same planned episodes of the ``training`` suite into a fresh
temporary dataset (expert driving at 10 Hz, sensors and labels rendered on the 2 Hz recorded
frames only). The last line is one JSON object with ``frames_per_s_{paper,small}_{1,2}w``.

Usage: ``python benchmarks/collect_speed.py [--episodes 4]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pcsg_bench.expert.recorder import CollectConfig, collect


def measure(preset: str, workers: int, episodes: int) -> tuple[float, int, float]:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = CollectConfig(
            out=os.path.join(tmp, "ds"),
            suite="training",
            episodes=episodes,
            sensors=preset,
            workers=workers,
        )
        t0 = time.perf_counter()
        info = collect(cfg, progress=False)
        wall = time.perf_counter() - t0
    frames = int(info["totals"]["frames"])
    return frames / wall, frames, wall


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=4, help="episodes per configuration")
    args = parser.parse_args()
    out = {}
    for preset in ("paper", "small"):
        for workers in (1, 2):
            rate, frames, wall = measure(preset, workers, args.episodes)
            out[f"frames_per_s_{preset}_{workers}w"] = round(rate, 1)
            print(
                f"{preset:5s} {workers} worker(s): {frames} frames in {wall:.1f} s = {rate:.1f} frames/s"
            )
    out["episodes"] = args.episodes
    print(json.dumps(out))


if __name__ == "__main__":
    main()
