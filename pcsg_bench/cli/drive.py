"""``pcsg-bench drive``: a quick look, an agent driving routes with the criteria printed."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.agent_checks import check_agent
from pcsg_bench.cli.common import add_command, positive_int, seed_int
from pcsg_bench.cli.paths import check_output

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``drive``."""
    drive = add_command(
        sub,
        "drive",
        "drive an agent on routes and print the criteria",
        [
            "pcsg-bench drive --suite smoke --agent route_follower",
            "pcsg-bench drive --suite training --episodes 3 --agent random --seed 7",
            "pcsg-bench drive --suite smoke --route smoke/stop-right --agent route_follower --video run.mp4",
        ],
        _cmd_drive,
    )
    drive.add_argument("--suite", default="smoke", help="route suite (default: smoke)")
    drive.add_argument(
        "--route", default=None, help="route id (default: drawn per episode from the seed)"
    )
    drive.add_argument("--agent", default="route_follower", help="agent name or module:Class")
    drive.add_argument(
        "--episodes", type=positive_int, default=1, help="episodes to run (default 1)"
    )
    drive.add_argument(
        "--seed", type=seed_int, default=0, help="seed of the first episode (default 0)"
    )
    drive.add_argument("--video", default=None, help="write an mp4 of the debug view to this path")
    drive.add_argument("--force", action="store_true", help="replace an existing --video file")


def _cmd_drive(args: argparse.Namespace) -> None:
    import gymnasium as gym

    import pcsg_bench  # noqa: F401  (registers the env)
    from pcsg_bench.agents.registry import make_agent
    from pcsg_bench.rollout import run_episode

    check_agent(args.agent, takes_checkpoint=False)
    if args.video is not None:
        check_output(
            args.video,
            "--video",
            folder=False,
            suffix=".mp4",
            existing_ok=args.force,
            again="--force",
        )
    _check_route(args.suite, args.route)
    agent = make_agent(args.agent)
    env = gym.make(
        "PCSGUrban-v0",
        suite=args.suite,
        route=args.route,
        sensors=getattr(agent, "sensors", None),
        render_mode="rgb_array" if args.video else None,
    )
    writer = None
    if args.video:
        from pcsg_bench.envs.video import VideoWriter

        writer = VideoWriter(args.video, fps=10)

    def on_step(e, _obs, _info) -> None:
        writer.add(e.render())

    print(f"{'route':28s} {'seed':>4s} {'status':40s} {'RC%':>6s} {'steps':>6s}  infractions")
    for k in range(args.episodes):
        seed = args.seed + k
        result = run_episode(env, agent, seed=seed, on_step=on_step if writer else None)
        s = result.summary
        infr = {key: n for key, n in s["infractions"].items() if n}
        status = s["status"] if result.error is None else f"agent error: {result.error}"
        print(
            f"{result.route_id:28s} {seed:4d} {status:40s} {s['route_completion']:6.1f} {result.steps:6d}  {infr or '-'}"
        )
    if writer is not None:
        path = writer.close()
        print(f"video: {path}")
    env.close()


def _check_route(suite: str, route: str | None) -> None:
    """The suite exists and holds ``route``: before the env is built."""
    from pcsg_bench.envs.suites import get_suite

    chosen = get_suite(suite)  # raises with the valid names
    if route is not None:
        chosen.spec(route)  # raises with the suite's routes
