"""``pcsg-bench``: the command-line interface (a thin layer over the library).

Every sub-command prints examples with ``--help``. Errors in the user's input (unknown names,
bad values, missing files) are reported in one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

__all__ = ["main"]


class CLIError(Exception):
    """A user error: printed without a traceback, exit status 2."""


def _formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)


def _examples(*lines: str) -> str:
    return "examples:\n" + "\n".join(f"  {line}" for line in lines)


# --------------------------------------------------------------------------- routes
def _cmd_routes_list(args: argparse.Namespace) -> None:
    from pcsg_bench.envs.suites import get_suite, list_suites

    if args.suite is None:
        for suite in list_suites():
            print(f"{suite.name:24s} {len(suite):5d} routes  {suite.description}")
        return
    suite = get_suite(args.suite)
    from pcsg_bench.envs.suites import get_route

    print(f"{'route':28s} {'town':12s} {'length_m':>9s} {'junctions':>9s} scenarios")
    for rid in suite.route_ids[: args.limit]:
        route = get_route(suite, rid)
        kinds = ",".join(sc.get("type", "?") for sc in route.scenarios) or "-"
        print(f"{rid:28s} {route.town:12s} {route.length:9.1f} {len(route.junctions):9d} {kinds}")
    if len(suite) > args.limit:
        print(f"... {len(suite) - args.limit} more (use --limit)")


# ---------------------------------------------------------------------------- drive
def _cmd_drive(args: argparse.Namespace) -> None:
    import gymnasium as gym

    import pcsg_bench  # noqa: F401  (registers the env)
    from pcsg_bench.agents.registry import make_agent
    from pcsg_bench.rollout import run_episode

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


# ----------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="pcsg-bench",
        description="Headless, CPU-fast closed-loop urban driving benchmark with CARLA leaderboard metrics.",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench routes list",
            "pcsg-bench drive --suite smoke --agent route_follower",
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    routes = sub.add_parser(
        "routes",
        help="list route suites and routes",
        formatter_class=_formatter,
        epilog=_examples("pcsg-bench routes list", "pcsg-bench routes list --suite smoke"),
    )
    rsub = routes.add_subparsers(dest="routes_command", metavar="ACTION", required=True)
    rlist = rsub.add_parser(
        "list",
        help="list suites, or the routes of one suite",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench routes list", "pcsg-bench routes list --suite training --limit 5"
        ),
    )
    rlist.add_argument("--suite", help="show the routes of this suite")
    rlist.add_argument(
        "--limit", type=_positive_int, default=50, help="at most this many routes (default 50)"
    )
    rlist.set_defaults(func=_cmd_routes_list)

    drive = sub.add_parser(
        "drive",
        help="drive an agent on routes and print the criteria",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench drive --suite smoke --agent route_follower",
            "pcsg-bench drive --suite training --episodes 3 --agent random --seed 7",
            "pcsg-bench drive --suite smoke --route smoke/stop-right --agent route_follower --video run.mp4",
        ),
    )
    drive.add_argument("--suite", default="smoke", help="route suite (default: smoke)")
    drive.add_argument(
        "--route", default=None, help="route id (default: drawn per episode from the seed)"
    )
    drive.add_argument("--agent", default="route_follower", help="agent name or module:Class")
    drive.add_argument(
        "--episodes", type=_positive_int, default=1, help="episodes to run (default 1)"
    )
    drive.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    drive.add_argument("--video", default=None, help="write an mp4 of the debug view to this path")
    drive.set_defaults(func=_cmd_drive)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pcsg-bench`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], None] = args.func
    try:
        func(args)
    except (CLIError, ValueError, FileNotFoundError) as exc:
        if os.environ.get("PCSG_BENCH_DEBUG"):
            raise
        print(f"pcsg-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
