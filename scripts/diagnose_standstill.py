"""Why does a learned driver stand? Drive a checkpoint on one route and report each standstill.

The learning ladder's runs end *blocked* (``results/ladder/README.md``): the car stops and never
moves off. This script drives one route with a checkpoint agent, shadowed by the expert (the
same labeller ``pcsg-bench dagger`` uses), and each time the ego has stood for one of the
``--at`` durations it records what the network predicts (waypoints, the controller's desired
speed and brake, the light and stop-sign heads) beside what the expert would do from that exact
state (its action, target speed and hazards). At the first report of ``--pictures-at`` it also
writes the camera and the LiDAR BEV it saw.

Example::

    python scripts/diagnose_standstill.py --agent pcsg --checkpoint runs/r1/best \\
        --route town05-long-like/03 --seed 0 --out results/ladder/diagnosis/r1-route03
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import gymnasium as gym
import numpy as np

import pcsg_bench  # noqa: F401  (registers PCSGUrban-v0)
from pcsg_bench.agents.creep import CreepConfig
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.expert.labeller import ExpertLabeller
from pcsg_bench.rollout import run_episode

#: Standing (below ``standing_speed``) and the env step (``step_s``) as the creeping rule counts them.
CREEP = CreepConfig()
#: Nearest-neighbour upscaling of the saved pictures (the ``small`` camera is tiny) [-].
PICTURE_SCALE = 4


@dataclass(frozen=True)
class StandstillReport:
    """What the learner predicts and the expert would do after ``standing_s`` of standing."""

    time_s: float
    standing_s: float
    target_point: list[float]
    command: int
    waypoints: list[list[float]]
    desired_speed: float
    brake: bool
    light_probs: list[float] | None
    stop_probs: list[float] | None
    expert_action: list[float]
    expert_target_speed: float
    expert_hazards: list[int]
    lidar_above_cells: int


class _Done(Exception):
    """Raised from the step callback once the last report is written."""


def _softmax(logits: Any) -> list[float] | None:
    if logits is None:
        return None
    z = np.asarray(logits, dtype=np.float64).reshape(-1)
    p = np.exp(z - z.max())
    return np.round(p / p.sum(), 3).tolist()


def diagnose(
    agent_name: str,
    checkpoint: str,
    route: str,
    seed: int,
    at_s: list[float],
    out: Path,
    pictures_at_s: float | None = None,
) -> list[StandstillReport]:
    """Drive ``route`` (``suite/id``) and report at each standing duration in ``at_s``.

    Writes ``out/reports.jsonl`` and, at ``pictures_at_s``, ``out/rgb.png`` and ``out/lidar.png``.
    Stops driving after the last report of the first standstill that reaches ``max(at_s)``.
    """
    suite, _, name = route.partition("/")
    if not name:
        raise ValueError(f"--route must be SUITE/ID, got {route!r}")
    agent = make_agent(agent_name, checkpoint=checkpoint)
    env = gym.make("PCSGUrban-v0", suite=suite, sensors=agent.sensors)
    labeller = ExpertLabeller()
    marks = {CREEP.steps(s): s for s in at_s}
    state = {"t": 0, "stand": 0}
    reports: list[StandstillReport] = []
    out.mkdir(parents=True, exist_ok=True)

    def on_step(e: Any, obs: dict, info: dict) -> None:
        if state["t"] == 0:
            labeller.bind(e.unwrapped)
            labeller.reset({})
        state["t"] += 1
        standing = float(obs["measurements"][0]) < CREEP.standing_speed
        state["stand"] = state["stand"] + 1 if standing else 0
        if state["stand"] not in marks:
            return
        pred = agent.outputs(obs, ("waypoints", "traffic_light", "stop_sign"))
        action = labeller.observe(obs)
        expert = labeller.expert
        last = agent.controller.last
        reports.append(
            StandstillReport(
                time_s=round(state["t"] * CREEP.step_s, 1),
                standing_s=marks[state["stand"]],
                target_point=np.round(obs["target_point"], 2).tolist(),
                command=int(obs["command"]),
                waypoints=np.round(np.asarray(pred["waypoints"]).reshape(-1, 2), 3).tolist(),
                desired_speed=round(float(last["desired_speed"]), 3),
                brake=bool(last["brake"]),
                light_probs=_softmax(pred.get("traffic_light")),
                stop_probs=_softmax(pred.get("stop_sign")),
                expert_action=np.round(np.asarray(action, dtype=np.float64), 3).tolist(),
                expert_target_speed=round(float(expert.target_speed), 3),
                expert_hazards=np.asarray(expert.hazards, dtype=int).tolist(),
                lidar_above_cells=int((np.asarray(obs["lidar_bev"])[1] > 0).sum()),
            )
        )
        if pictures_at_s is not None and marks[state["stand"]] == pictures_at_s:
            _save_pictures(obs, out)
        if state["stand"] == max(marks):
            raise _Done

    try:
        run_episode(env, agent, seed, route=route, on_step=on_step, reraise=True)
    except _Done:
        pass
    finally:
        env.close()
    with open(out / "reports.jsonl", "w") as f:
        for r in reports:
            f.write(json.dumps(asdict(r)) + "\n")
    return reports


def _save_pictures(obs: dict, out: Path) -> None:
    """The camera and the LiDAR BEV (ground | above-ground side by side), upscaled."""
    rgb = cv2.cvtColor(np.asarray(obs["rgb"], dtype=np.uint8), cv2.COLOR_RGB2BGR)
    bev = np.asarray(obs["lidar_bev"], dtype=np.float32)
    lidar = (np.clip(np.concatenate([bev[0], bev[1]], axis=1), 0, 1) * 255).astype(np.uint8)
    for name, img in (("rgb", rgb), ("lidar", lidar)):
        big = cv2.resize(
            img, None, fx=PICTURE_SCALE, fy=PICTURE_SCALE, interpolation=cv2.INTER_NEAREST
        )
        cv2.imwrite(str(out / f"{name}.png"), big)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--agent", default="pcsg", help="registered checkpoint agent")
    parser.add_argument("--checkpoint", required=True, help="checkpoint folder (RUN/best)")
    parser.add_argument("--route", required=True, help="SUITE/ID, e.g. town05-long-like/03")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed")
    parser.add_argument(
        "--at", type=float, nargs="+", default=[3, 10, 30, 60, 120], help="standing times [s]"
    )
    parser.add_argument(
        "--pictures-at", type=float, default=30, help="standing time of the pictures [s]"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    if any(not s > 0 for s in args.at):
        parser.error("--at: standing times must be > 0 s")
    if not Path(args.checkpoint, "config.json").is_file():
        parser.error(f"--checkpoint {args.checkpoint}: no checkpoint there (config.json)")
    reports = diagnose(
        args.agent, args.checkpoint, args.route, args.seed, args.at, args.out, args.pictures_at
    )
    for r in reports:
        print(json.dumps(asdict(r)))
    if not reports:
        print("the ego never stood as long as --at asks", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
