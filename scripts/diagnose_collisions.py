"""How does a learned driver collide? Replay an evaluation's collisions and report their geometry.

The learning ladder's runs end standing against what they hit (``results/ladder/README.md``).
This script reads an evaluation's ``results.json``, replays every route × seed whose record has
a collision of the asked kind (same agent, checkpoint and env reset seed as the evaluator: a
replay is the same run, step for step), and at its first such collision reports where the other
road user was ``--lookback`` seconds before the contact, in the ego frame (x ahead, y left),
its heading relative to the ego's, both speeds, and what the agent's controller wanted then
(desired speed, brake, and the brake head's probability for a model with one). Each collision
gets a class from that geometry: ``rear-end`` (the other ahead within ±2.5 m of the ego's axis,
heading within 30° of the ego's), ``head-on`` (heading more than 150° off) or ``crossing``.

Example::

    python scripts/diagnose_collisions.py --results results/ladder/r4-nomeas-dagger2/results.json \\
        --out results/ladder/diagnosis/r4-collisions
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

import pcsg_bench  # noqa: F401  (registers PCSGUrban-v0)
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.leaderboard.evaluator import Run
from pcsg_bench.rollout import run_episode

#: Seconds of history kept before the contact [s].
HISTORY_S = 5.0
#: The classes' thresholds: lateral offset of a rear-end [m], heading differences [deg].
REAR_END_LATERAL_M = 2.5
REAR_END_YAW_DEG = 30.0
HEAD_ON_YAW_DEG = 150.0


@dataclass(frozen=True)
class CollisionReport:
    """One replayed collision, seen ``lookback_s`` before the contact."""

    route_id: str
    seed: int
    kind: str
    recorded_time_s: float
    replayed_time_s: float
    other_id: int | None
    lookback_s: float
    ego_speed: float
    other_rel_x: float | None
    other_rel_y: float | None
    other_rel_yaw_deg: float | None
    other_speed: float | None
    desired_speed: float | None
    braking: bool | None
    brake_prob: float | None
    geometry: str


class _Contact(Exception):
    """Raised from the step callback at the first collision of the asked kind."""


def classify(rel_x: float | None, rel_y: float | None, rel_yaw_deg: float | None) -> str:
    """``rear-end``, ``head-on``, ``crossing`` or ``unknown`` (the other was not seen)."""
    if rel_x is None or rel_y is None or rel_yaw_deg is None:
        return "unknown"
    if abs(rel_yaw_deg) > HEAD_ON_YAW_DEG:
        return "head-on"
    if rel_x > 0 and abs(rel_y) < REAR_END_LATERAL_M and abs(rel_yaw_deg) < REAR_END_YAW_DEG:
        return "rear-end"
    return "crossing"


def _snapshot(env: Any, agent: Any) -> dict[str, Any]:
    """The ego, every road user with an id and the controller's wish, at this step."""
    world = env.unwrapped.world
    ego = world.ego
    last = getattr(getattr(agent, "controller", None), "last", None) or {}
    return {
        "time": world.time,
        "ego": (float(ego.position[0]), float(ego.position[1]), float(ego.heading), ego.speed),
        "others": {
            a.actor_id: (float(a.position[0]), float(a.position[1]), float(a.heading), a.speed)
            for a in world.actors()
            if getattr(a, "actor_id", None) is not None
        },
        "desired": last.get("desired_speed"),
        "braking": None if "brake" not in last else bool(last["brake"]),
        "brake_prob": getattr(agent, "last_brake_prob", None),
    }


def _report(record: dict, kind: str, history: list[dict], other: int | None, lookback_s: float):
    contact = history[-1]
    then = min(history, key=lambda h: abs(contact["time"] - lookback_s - h["time"]))
    x, y, h, v = then["ego"]
    rel = [None] * 4
    o = then["others"].get(other)
    if o is not None:
        dx, dy = o[0] - x, o[1] - y
        rel = [
            math.cos(h) * dx + math.sin(h) * dy,
            -math.sin(h) * dx + math.cos(h) * dy,
            (math.degrees(o[2] - h) + 180.0) % 360.0 - 180.0,
            float(o[3]),
        ]
    first = next(e for e in record["events"] if e["type"] == kind)
    return CollisionReport(
        route_id=record["route_id"],
        seed=int(record["seed"]),
        kind=kind,
        recorded_time_s=round(float(first["time"]), 2),
        replayed_time_s=round(float(contact["time"]), 2),
        other_id=other,
        lookback_s=round(contact["time"] - then["time"], 2),
        ego_speed=round(float(v), 2),
        other_rel_x=None if rel[0] is None else round(rel[0], 2),
        other_rel_y=None if rel[1] is None else round(rel[1], 2),
        other_rel_yaw_deg=None if rel[2] is None else round(rel[2], 1),
        other_speed=None if rel[3] is None else round(rel[3], 2),
        desired_speed=None if then["desired"] is None else round(float(then["desired"]), 2),
        braking=then["braking"],
        brake_prob=None if then["brake_prob"] is None else round(float(then["brake_prob"]), 3),
        geometry=classify(*rel[:3]),
    )


def replay(record: dict, suite_ids: list[str], agent: Any, kind: str, lookback_s: float):
    """Replay one record's run up to its first ``kind`` event; its report."""
    route_index = suite_ids.index(record["route_id"])
    seed = Run(0, record["route_id"], route_index, int(record["seed"])).reset_seed
    suite = record["route_id"].rpartition("/")[0]
    env = gym.make("PCSGUrban-v0", suite=suite, sensors=getattr(agent, "sensors", None))
    history: collections.deque = collections.deque(maxlen=int(HISTORY_S / 0.1) + 1)
    hit: list[int | None] = [None]

    def on_step(e: Any, obs: dict, info: dict) -> None:
        history.append(_snapshot(e, agent))
        for ev in info.get("events", []):
            if ev["type"] == kind:
                hit[0] = (ev.get("other") or {}).get("id")
                raise _Contact

    try:
        run_episode(env, agent, seed, route=record["route_id"], on_step=on_step, reraise=True)
    except _Contact:
        return _report(record, kind, list(history), hit[0], lookback_s)
    finally:
        env.close()
    return None  # the replay did not collide: reported by the caller


def diagnose(results: Path, kind: str, lookback_s: float, out: Path, checkpoint: str | None):
    """Replay every collision of ``kind`` in ``results``; writes ``out/collisions.jsonl``."""
    from pcsg_bench.envs.suites import get_suite

    doc = json.loads(results.read_text())
    plan = doc["meta"]["plan"]
    records = [
        r for r in doc["_checkpoint"]["records"] if any(e["type"] == kind for e in r["events"])
    ]
    kwargs = {"checkpoint": checkpoint or plan["checkpoint"]} if plan.get("checkpoint") else {}
    if plan.get("creep"):
        from pcsg_bench.agents.creep import CreepConfig

        kwargs["creep"] = CreepConfig(**plan["creep"])
    agent = make_agent(plan["agent"], **kwargs)
    ids = list(get_suite(plan["suite"]).route_ids)
    out.mkdir(parents=True, exist_ok=True)
    reports, missed = [], []
    for record in records:
        rep = replay(record, ids, agent, kind, lookback_s)
        if rep is None:
            missed.append(f"{record['route_id']}#{record['seed']}")
        else:
            reports.append(rep)
    with open(out / "collisions.jsonl", "w") as f:
        for r in reports:
            f.write(json.dumps(asdict(r)) + "\n")
    return reports, missed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--results", type=Path, required=True, help="an evaluation's results.json")
    parser.add_argument(
        "--kind",
        default="collisions_vehicle",
        choices=("collisions_vehicle", "collisions_pedestrian", "collisions_layout"),
        help="which collisions to replay",
    )
    parser.add_argument("--lookback", type=float, default=2.0, help="seconds before the contact")
    parser.add_argument("--checkpoint", help="checkpoint to drive (default: the evaluation's)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    if not args.results.is_file():
        parser.error(f"--results {args.results}: no such file")
    if not 0 < args.lookback <= HISTORY_S:
        parser.error(f"--lookback must be in (0, {HISTORY_S}] s")
    reports, missed = diagnose(args.results, args.kind, args.lookback, args.out, args.checkpoint)
    for r in reports:
        print(json.dumps(asdict(r)))
    counts = collections.Counter(r.geometry for r in reports)
    print(f"{len(reports)} collisions replayed: {dict(counts)}", file=sys.stderr)
    if missed:
        print(f"not reproduced (another checkpoint or version?): {missed}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
