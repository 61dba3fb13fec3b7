"""Scale-out speed: ``collect`` and ``evaluate`` on the local and Ray backends, 1 and 2 workers.

Each setting runs the same work into a fresh folder: ``evaluate`` drives the expert on the first
``--routes`` routes of ``town05-short-like``, ``collect`` records ``--episodes`` expert episodes of
the ``training`` suite with ``small`` sensors. Rounds of all settings are interleaved so machine
noise affects all alike, and the best round of each counts. Ray runs on one local instance started
by this process (``num_cpus`` = the most workers measured), so the figures are the steady state
of a running cluster; the time that instance took to start (what a command without
``--ray-address`` pays once) is reported as ``ray_start_s``. The outputs of every setting are
checked identical to local×1's. Ratios are against local×1 measured in the same process; the last
line is one JSON object.

Usage: ``python benchmarks/backend_speed.py [--routes 4] [--episodes 4] [--repeats 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pcsg_bench.expert.recorder import CollectConfig, collect
from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.leaderboard.results import load_results

SETTINGS = (("local", 1), ("local", 2), ("ray", 1), ("ray", 2))


def _records(path: Path) -> list[dict]:
    """The records without their wall-clock field (the rest must match across settings)."""
    out = []
    for record in load_results(path).records:
        d = record.to_json()
        d["meta"].pop("duration_system")
        out.append(d)
    return out


def _files(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((root / "episodes").iterdir())}


def run_evaluate(out: Path, backend: str, workers: int, routes: int) -> tuple[float, object]:
    ids = tuple(f"town05-short-like/{k:02d}" for k in range(routes))
    config = EvalConfig(
        routes="town05-short-like",
        route_ids=ids,
        agent="expert",
        out=str(out),
        backend=backend,
        workers=workers,
    )
    t0 = time.perf_counter()
    path = evaluate(config, progress=False)
    return time.perf_counter() - t0, _records(path)


def run_collect(out: Path, backend: str, workers: int, episodes: int) -> tuple[float, object]:
    config = CollectConfig(
        out=str(out), suite="training", episodes=episodes, backend=backend, workers=workers
    )
    t0 = time.perf_counter()
    collect(config, progress=False)
    return time.perf_counter() - t0, _files(out)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--routes", type=int, default=4, help="town05-short-like routes evaluated")
    parser.add_argument("--episodes", type=int, default=4, help="training episodes collected")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved rounds of each setting")
    args = parser.parse_args()

    import ray

    t0 = time.perf_counter()
    ray.init(address="local", num_cpus=max(w for _, w in SETTINGS), include_dashboard=False)
    ray_start = time.perf_counter() - t0
    jobs = {
        "evaluate": lambda out, b, w: run_evaluate(out, b, w, args.routes),
        "collect": lambda out, b, w: run_collect(out, b, w, args.episodes),
    }
    best = {(job, s): float("inf") for job in jobs for s in SETTINGS}
    reference: dict[str, object] = {}
    tmp = Path(tempfile.mkdtemp(prefix="backend-speed-"))
    try:
        for round_ in range(args.repeats):
            for job, run in jobs.items():
                for backend, workers in SETTINGS:
                    out = tmp / f"{job}-{backend}-{workers}-{round_}"
                    wall, result = run(out, backend, workers)
                    assert reference.setdefault(job, result) == result, f"{job} {backend} differs"
                    best[job, (backend, workers)] = min(best[job, (backend, workers)], wall)
                    print(f"round {round_} {job} {backend}×{workers}: {wall:.1f} s")
                    shutil.rmtree(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        ray.shutdown()
    summary: dict[str, object] = {
        "routes": args.routes,
        "episodes": args.episodes,
        "repeats": args.repeats,
        "cores": len(os.sched_getaffinity(0)),
        "ray_start_s": round(ray_start, 1),
    }
    for job in jobs:
        base = best[job, ("local", 1)]
        for backend, workers in SETTINGS:
            wall = best[job, (backend, workers)]
            summary[f"{job}_{backend}{workers}_s"] = round(wall, 2)
            summary[f"{job}_{backend}{workers}_speedup"] = round(base / wall, 2)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
