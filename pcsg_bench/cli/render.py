"""``pcsg-bench render``: a video of a route's debug view, or PNGs of one frame's sensors."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.agent_checks import check_agent
from pcsg_bench.cli.common import CLIError, add_command, non_negative_int, positive_int, seed_int
from pcsg_bench.cli.paths import check_output
from pcsg_bench.cli.routes import split_route
from pcsg_bench.core.bounds import MAX_VIDEO_STEPS, check_at_most
from pcsg_bench.envs.sensors.presets import SENSOR_PRESETS

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``render``."""
    rd = add_command(
        sub,
        "render",
        "video or PNG snapshots of a route with its sensors",
        [
            "pcsg-bench render --route smoke/stop-right --out run.mp4",
            "pcsg-bench render --route town05-long-like/00 --frame 860 --out frames/",
            "pcsg-bench render --route smoke/signal-left --agent expert --sensors small --out run.mp4",
            "pcsg-bench render --suite heldout.json --route heldout/01 --out run.mp4",
        ],
        _cmd_render,
    )
    rd.add_argument("--route", default=None, help="route id (or a suite: its first route)")
    rd.add_argument("--suite", default=None, help="the route's suite (name or suite file)")
    rd.add_argument("--out", required=True, help="an .mp4 path, or a folder with --frame")
    rd.add_argument("--force", action="store_true", help="replace an existing --out video")
    rd.add_argument(
        "--frame",
        type=non_negative_int,
        default=None,
        help="write PNGs of this frame (steps after reset)",
    )
    rd.add_argument("--agent", default="expert", help="who drives (default expert)")
    rd.add_argument(
        "--sensors",
        default=None,
        choices=sorted(SENSOR_PRESETS),
        help="sensor preset (default: the agent's, e.g. a checkpoint's small; else paper)",
    )
    rd.add_argument("--seed", type=seed_int, default=0, help="reset seed (default 0)")
    rd.add_argument(
        "--max-steps", type=positive_int, default=None, help="stop the video after this many steps"
    )


def _cmd_render(args: argparse.Namespace) -> None:
    from pcsg_bench.snapshots import render_route_frame, render_route_video

    suite, route_id = split_route(args.route, args.suite)
    route = route_id if route_id is not None else 0
    check_agent(args.agent, takes_checkpoint=False)
    if args.frame is not None:
        check_output(args.out, folder=True)
        files = render_route_frame(
            suite,
            route,
            args.frame,
            args.out,
            seed=args.seed,
            sensors=args.sensors,
            agent_name=args.agent,
        )
        for path in files.values():
            print(path)
        return
    if not str(args.out).endswith(".mp4"):
        raise CLIError(
            f"--out must be an .mp4 file for a video (or give --frame K for PNGs), got {args.out}"
        )
    check_output(args.out, folder=False, suffix=".mp4", existing_ok=args.force, again="--force")
    if args.max_steps is not None:
        check_at_most("--max-steps", args.max_steps, MAX_VIDEO_STEPS, "steps")
    path = render_route_video(
        suite,
        route,
        args.out,
        seed=args.seed,
        sensors=args.sensors,
        agent_name=args.agent,
        max_steps=args.max_steps,
    )
    print(path)
