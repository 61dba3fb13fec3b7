"""Expert generalisation: the expert on towns the repository never uses.

For ``--towns`` town seeds drawn from ``--seed``, ``pcsg-bench suite generate`` builds a town from
random ``TownSpec`` parameters and ``--routes`` routes of ``--length`` metres with scenarios
attached like ``town05-long-like``; the expert is evaluated on each suite with the leaderboard
evaluator. Prints one line per town and, last, one JSON object with the pooled figures (DS, RC,
IS, completed routes, red lights and stop infractions, collisions). Suites and results are kept
under ``--out`` (a rerun resumes).

Usage: ``python benchmarks/expert_generalisation.py --towns 10 --seed 0 [--routes 5]
[--length 400-1200] [--seeds 1] [--workers 2] [--out runs/generalisation]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np

from pcsg_bench.core.events import STATUS_COMPLETED
from pcsg_bench.envs.suites.files import save_suite
from pcsg_bench.envs.suites.generation import generate_suite
from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.leaderboard.metrics import global_metrics
from pcsg_bench.leaderboard.results import load_results


def town_seeds(seed: int, towns: int) -> list[int]:
    """``towns`` distinct town seeds drawn from ``seed`` (none of the named towns' seeds)."""
    rng = np.random.default_rng((seed, 0x6E6))
    return [int(s) for s in rng.choice(1_000_000, size=towns, replace=False)]


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--towns", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--routes", type=int, default=5)
    p.add_argument("--length", default="400-1200", help="route length range A-B [m]")
    p.add_argument("--seeds", type=int, default=1, help="evaluation seeds per suite")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--agent", default="expert")
    p.add_argument("--out", default="runs/generalisation")
    args = p.parse_args(argv)
    lo, hi = (float(v) for v in args.length.split("-"))
    out = Path(args.out) / f"seed-{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = []
    per_town = []
    for ts in town_seeds(args.seed, args.towns):
        path = out / f"town-{ts}.json"
        if not path.exists():
            save_suite(path, generate_suite(ts, args.routes, (lo, hi)))
        ev = out / f"{args.agent}-town-{ts}"
        config = EvalConfig(
            routes=str(path),
            agent=args.agent,
            out=str(ev),
            seeds=args.seeds,
            workers=args.workers,
            resume=(ev / "results.json").exists(),
        )
        recs = load_results(evaluate(config, progress=False)).records
        records += recs
        g = global_metrics([r.outcome() for r in recs])
        done = sum(r.status == STATUS_COMPLETED for r in recs)
        per_town.append({"town_seed": ts, "ds": g.driving_score.mean, "completed": done})
        counts = {k: v for k, v in g.infraction_counts.items() if v}
        print(
            f"town seed {ts:6d}: DS {g.driving_score.mean:6.2f}  RC {g.route_completion.mean:6.2f}"
            f"  completed {done}/{len(recs)}  {g.route_km:.1f} km  {counts}",
            file=sys.stderr,
        )
    g = global_metrics([r.outcome() for r in records])
    result = {
        "agent": args.agent,
        "seed": args.seed,
        "towns": args.towns,
        "routes": len(records),
        "route_km": round(g.route_km, 2),
        "driving_score": round(g.driving_score.mean, 2),
        "route_completion": round(g.route_completion.mean, 2),
        "infraction_score": round(g.infraction_score.mean, 3),
        "completed": sum(r.status == STATUS_COMPLETED for r in records),
        "infractions": g.infraction_counts,
        "worst_town_ds": round(min(t["ds"] for t in per_town), 2),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
