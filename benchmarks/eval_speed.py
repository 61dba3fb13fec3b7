"""Evaluation speed: a learned model on a whole suite, against the expert in the same process.

Runs ``evaluate`` of ``--agent`` (``pcsg`` by default) on ``--routes`` (``town05-long-like``) with
``--seeds`` seeds and ``--workers`` workers, then the same of the expert (no sensors, no network:
the cost of the simulation alone). Without ``--checkpoint`` the model is a freshly initialised
``--preset`` network (seed 0) saved to a temporary checkpoint: its cost per step is a trained
model's, but it drives differently (it rarely completes a route, so its routes end by the
blocked or time-out rules), so ``wall_s`` is only a trained model's wall time when a trained
checkpoint is given; ``sim_s_per_wall_s`` (simulated seconds of all routes per wall second)
compares either. The last line is one JSON object.

Usage: ``python benchmarks/eval_speed.py [--checkpoint RUN/best] [--agent pcsg] [--preset small]
[--routes town05-long-like] [--seeds 1] [--workers 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import torch

from pcsg_bench.agents.checkpoint import save_checkpoint
from pcsg_bench.agents.model_kinds import MODEL_KINDS
from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.leaderboard.results import load_results


def fresh_checkpoint(agent: str, preset: str, folder: Path) -> Path:
    """A freshly initialised (seed 0) model of ``agent`` at ``preset``, saved in ``folder``."""
    kind = MODEL_KINDS[agent]
    config = kind.config_cls.preset(preset)
    torch.manual_seed(0)
    return save_checkpoint(folder, kind.model_cls(config), config, {"untrained": True})


def run(agent: str, checkpoint: str | None, args: argparse.Namespace, out: Path) -> dict:
    """Evaluate once; the wall time, simulated time and mean route completion."""
    config = EvalConfig(
        routes=args.routes,
        agent=agent,
        checkpoint=checkpoint,
        out=str(out),
        seeds=args.seeds,
        workers=args.workers,
    )
    t0 = time.perf_counter()
    path = evaluate(config, progress=False)
    wall = time.perf_counter() - t0
    records = load_results(path).records
    sim = sum(r.meta.duration_game for r in records)
    rc = sum(r.scores.score_route for r in records) / len(records)
    print(f"{agent}: {len(records)} routes, {wall:.1f} s wall, {sim:.0f} s simulated, RC {rc:.1f}")
    return {
        "wall_s": round(wall, 1),
        "sim_s": round(sim, 1),
        "sim_s_per_wall_s": round(sim / wall, 2),
        "route_completion": round(rc, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--checkpoint", help="a trained checkpoint (default: an untrained one)")
    parser.add_argument("--agent", default="pcsg", choices=sorted(MODEL_KINDS))
    parser.add_argument("--preset", default="small", help="preset of the untrained model")
    parser.add_argument("--routes", default="town05-long-like")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="eval-speed-") as tmp:
        root = Path(tmp)
        checkpoint = args.checkpoint
        if checkpoint is None:
            checkpoint = str(fresh_checkpoint(args.agent, args.preset, root / "untrained"))
        model = run(args.agent, checkpoint, args, root / "model")
        expert = run("expert", None, args, root / "expert")
    summary = {
        "agent": args.agent,
        "checkpoint": args.checkpoint or f"untrained {args.preset}",
        "routes": args.routes,
        "seeds": args.seeds,
        "workers": args.workers,
        "cores": len(os.sched_getaffinity(0)),
        **{f"model_{k}": v for k, v in model.items()},
        **{f"expert_{k}": v for k, v in expert.items()},
        "sim_rate_vs_expert": round(model["sim_s_per_wall_s"] / expert["sim_s_per_wall_s"], 3),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
