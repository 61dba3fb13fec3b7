"""``pcsg-bench``: the command-line interface (a thin layer over the library).

Every sub-command prints examples with ``--help``. Errors in the user's input (unknown names,
bad values, missing files) are reported in one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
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


def _cmd_routes_show(args: argparse.Namespace) -> None:
    from pcsg_bench.envs.render import draw_route_map
    from pcsg_bench.envs.suites import get_route, get_suite

    suite_name, route_id = _split_route(args.name, args.suite)
    suite = get_suite(suite_name)
    route = get_route(suite, route_id if route_id is not None else 0)
    draw_route_map(route, args.out)
    kinds = ", ".join(f"{sc['type']}" for sc in route.scenarios) or "none"
    print(
        f"{route.route_id}: {route.length:.0f} m, {len(route.junctions)} junctions, scenarios: {kinds} -> {args.out}"
    )


def _split_route(name: str | None, suite: str | None = None) -> tuple[str, str | None]:
    """(suite, route id or ``None`` for its first route) of a ``--route``/``routes show`` name.

    ``name`` is a suite (name or suite file), or a route id of a registered suite; with
    ``suite`` (a name or a suite file, e.g. a generated one), a route id of that suite or
    ``None``.
    """
    from pcsg_bench.envs.suites import get_suite, is_suite_path, list_suites

    if suite is not None:
        chosen = get_suite(suite)
        if name is None or name in (suite, chosen.name):
            return suite, None
        if name in chosen.route_ids:
            return suite, name
        shown = chosen.route_ids[:10]
        more = f" ... ({len(chosen)} routes)" if len(chosen) > 10 else ""
        raise CLIError(
            f"{name!r} is not a route of suite {chosen.name!r}; its routes: {shown}{more}"
        )
    if name is None:
        raise CLIError("give a route id or a suite (or --suite SUITE)")
    suites = {s.name: s for s in list_suites()}
    if name in suites:
        return name, None
    for s in suites.values():
        if name in s.route_ids:
            return s.name, name
    if is_suite_path(name):
        get_suite(name)  # a bad file fails here, with its problem
        return name, None
    raise CLIError(
        f"{name!r} is neither a suite ({sorted(suites)}), a suite file, nor a route id of one "
        "(a route of a suite file: --suite FILE ROUTE)"
    )


# ---------------------------------------------------------------------------- suite
def _cmd_suite_generate(args: argparse.Namespace) -> None:
    from pathlib import Path

    from pcsg_bench.envs.road.routes import build_route
    from pcsg_bench.envs.road.town import CONTROL_KINDS
    from pcsg_bench.envs.road.towns import get_town
    from pcsg_bench.envs.suites.files import save_suite
    from pcsg_bench.envs.suites.generation import generate_suite

    out = Path(args.out)
    if out.suffix != ".json":
        raise CLIError(f"--out must be a .json file, got {args.out}")
    if not out.parent.is_dir():
        raise CLIError(f"--out folder {out.parent} does not exist")
    if out.is_dir():
        raise CLIError(f"--out {args.out} is a folder")
    if out.exists() and not args.force:
        raise CLIError(f"{args.out} exists: pass --force to overwrite it")
    t0 = time.perf_counter()
    generated = generate_suite(
        args.town_seed, args.routes, args.length, name=args.name, seed=args.seed
    )
    save_suite(out, generated)
    wall = time.perf_counter() - t0
    town = get_town(generated.town)
    spec = generated.town
    counts = [(c, sum(j.control == c for j in town.junctions)) for c in CONTROL_KINDS]
    controls = ", ".join(f"{c} {n}" for c, n in counts)
    # Built from the spec: the town is registered by name only when the file is loaded.
    routes = [build_route(town, r) for r in generated.suite.routes]
    km = sum(r.length for r in routes) / 1000.0
    print(f"suite {generated.name}: {len(routes)} routes, {km:.1f} km -> {out}  ({wall:.1f} s)")
    print(
        f"town {spec.name}: {spec.columns}x{spec.rows} grid, {len(town.junctions)} junctions "
        f"({controls})"
    )
    print(f"{'route':32s} {'length_m':>9s} {'junctions':>9s} scenarios")
    for r in routes:
        kinds = ",".join(sc["type"] for sc in r.scenarios) or "-"
        print(f"{r.route_id:32s} {r.length:9.1f} {len(r.junctions):9d} {kinds}")
    print(f"evaluate on it: pcsg-bench evaluate --routes {out} --agent expert --out runs/heldout")


def _length_range(text: str) -> tuple[float, float]:
    """``A-B`` metres (order and range are checked by the generator)."""
    parts = text.split("-")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a length range A-B in metres (e.g. 300-600), got {text!r}"
        ) from None


# -------------------------------------------------------------------------- evaluate
def _cmd_evaluate(args: argparse.Namespace) -> None:
    from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
    from pcsg_bench.leaderboard.report import format_table, leaderboard_table
    from pcsg_bench.leaderboard.results import load_results

    config = EvalConfig(
        routes=args.routes,
        agent=args.agent,
        out=args.out,
        seeds=args.seeds,
        checkpoint=args.checkpoint,
        workers=args.workers,
        resume=args.resume,
        video=args.video,
        route_ids=tuple(args.route) if args.route else None,
    )
    t0 = time.perf_counter()
    path = evaluate(config, progress=not args.quiet)
    wall = time.perf_counter() - t0
    doc = load_results(path)
    print(format_table(leaderboard_table([doc])))
    failed = [r for r in doc.records if r.error]
    for r in failed:
        print(f"agent error on {r.route_id} seed {r.seed}: {r.error}")
    print(f"results: {path}  ({len(doc.records)} route runs, {wall:.0f} s wall)")


def _cmd_leaderboard(args: argparse.Namespace) -> None:
    from pcsg_bench.leaderboard.report import format_table, make_report

    files = make_report(
        args.dirs, args.out, route_map_fn=_route_map_fn(args.out) if args.maps else None
    )
    print(format_table(list(files.rows)))
    for path in (files.markdown, files.csv, files.scores_png, files.infractions_png):
        print(path)
    if args.maps:
        print(f"{args.out}/maps/")


def _route_map_fn(out_dir: str):
    """Per-route infraction maps drawn on the town map (for ``leaderboard --maps``)."""
    from pathlib import Path

    def draw(record) -> None:
        from pcsg_bench.envs.render import get_map
        from pcsg_bench.envs.road.towns import get_town
        from pcsg_bench.envs.suites import get_route
        from pcsg_bench.leaderboard.report import plot_route_map

        route = get_route(record.suite, record.route_id)
        m = get_map(get_town(route.town))
        safe = record.route_id.replace("/", "_")
        out = Path(out_dir) / "maps" / f"{record.agent}_{safe}_seed{record.seed}.png"
        title = f"{record.agent} {record.route_id} seed {record.seed}: DS {record.scores.score_composed:.1f}"
        plot_route_map(out, m.image, m.world_to_pixel, route.dense, list(record.events), title)

    return draw


# ---------------------------------------------------------------------------- collect
def _cmd_collect(args: argparse.Namespace) -> None:
    from pcsg_bench.expert.recorder import CollectConfig, collect

    config = CollectConfig(
        out=args.out,
        suite=args.suite,
        towns=tuple(args.towns) if args.towns else None,
        episodes=args.episodes,
        frames=args.frames,
        sensors=args.sensors,
        workers=args.workers,
        seed=args.seed,
        noise=args.noise,
        rule_violation_rate=args.rule_violation_rate,
        drop_infractions=args.drop_infractions,
        resume=args.resume,
    )
    t0 = time.perf_counter()
    info = collect(config, progress=not args.quiet)
    wall = time.perf_counter() - t0
    totals = info.get("totals", {})
    print(
        f"dataset {args.out}: {totals.get('episodes', '?')} episodes, {totals.get('frames', '?')} frames, "
        f"{totals.get('flagged_episodes', 0)} flagged with infractions, {wall:.0f} s wall"
    )


def _cmd_dataset_info(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import dataset_info

    print(dataset_info(args.dir))


# ------------------------------------------------------------------------------ train
def _cmd_train(args: argparse.Namespace) -> None:
    from pcsg_bench.agents.training import train, train_config_from_args

    options = {k: v for k, v in vars(args).items() if k not in ("command", "func")}
    config = train_config_from_args(**options)
    best = train(config)
    print(f"best checkpoint: {best}")
    print(
        f"evaluate it with: pcsg-bench evaluate --routes town05-long-like --agent {config.agent} "
        f"--checkpoint {best} --out runs/{config.agent}"
    )


# ----------------------------------------------------------------------------- render
def _cmd_render(args: argparse.Namespace) -> None:
    from pcsg_bench.snapshots import render_route_frame, render_route_video

    suite, route_id = _split_route(args.route, args.suite)
    route = route_id if route_id is not None else 0
    if args.frame is not None:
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


# ----------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="pcsg-bench",
        description="Headless, CPU-fast closed-loop urban driving benchmark with CARLA leaderboard metrics.",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench routes list",
            "pcsg-bench evaluate --routes town05-long-like --agent expert --seeds 1 --out runs/expert",
            "pcsg-bench collect --suite training --episodes 20 --out data/small --sensors small",
            "pcsg-bench drive --suite smoke --agent route_follower",
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json",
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
            "pcsg-bench routes list",
            "pcsg-bench routes list --suite training --limit 5",
            "pcsg-bench routes list --suite heldout.json",
        ),
    )
    rlist.add_argument("--suite", help="show the routes of this suite (name or suite file)")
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
    rshow = rsub.add_parser(
        "show",
        help="draw a route and its scenarios on the town map",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench routes show town05-long-like/03 --out route.png",
            "pcsg-bench routes show smoke --out smoke0.png",
            "pcsg-bench routes show --suite heldout.json heldout/02 --out route.png",
        ),
    )
    rshow.add_argument(
        "name", nargs="?", default=None, help="route id (or a suite: its first route)"
    )
    rshow.add_argument("--suite", default=None, help="the route's suite (name or suite file)")
    rshow.add_argument("--out", required=True, help="output PNG")
    rshow.set_defaults(func=_cmd_routes_show)

    su = sub.add_parser(
        "suite",
        help="make route suites (held-out towns and routes)",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json"
        ),
    )
    ssub = su.add_subparsers(dest="suite_command", metavar="ACTION", required=True)
    sgen = ssub.add_parser(
        "generate",
        help="a suite file: routes with scenarios in a town drawn from a seed",
        formatter_class=_formatter,
        description=(
            "Draw a town from --town-seed (grid, lanes, junction controls, props), pick --routes\n"
            "routes of --length metres spread over it with scenarios (S1, S3, S4, S7-S10, as\n"
            "town05-long-like) and write them with the town's spec to a JSON suite file, usable\n"
            "wherever a suite name is (evaluate --routes, routes list --suite, drive --suite)."
        ),
        epilog=_examples(
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json",
            "pcsg-bench suite generate --town-seed 7 --routes 32 --length 100-600 --name heldout-short --out short.json",
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --seed 3 --out heldout.json --force",
            "pcsg-bench routes list --suite heldout.json",
            "pcsg-bench evaluate --routes heldout.json --agent expert --out runs/expert-heldout",
        ),
    )
    sgen.add_argument(
        "--town-seed", type=int, required=True, help="seed of the town (named gen-SEED)"
    )
    sgen.add_argument("--routes", type=_positive_int, required=True, help="number of routes")
    sgen.add_argument(
        "--length", type=_length_range, required=True, help="route lengths A-B in metres"
    )
    sgen.add_argument("--out", required=True, help="the suite file to write (.json)")
    sgen.add_argument(
        "--name", default=None, help="suite name, the route ids' prefix (default from the args)"
    )
    sgen.add_argument(
        "--seed", type=int, default=None, help="seed of the route search (default: --town-seed)"
    )
    sgen.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    sgen.set_defaults(func=_cmd_suite_generate)

    ev = sub.add_parser(
        "evaluate",
        help="score an agent on a route suite (CARLA leaderboard metrics)",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench evaluate --routes town05-long-like --agent expert --seeds 1 --out runs/expert",
            "pcsg-bench evaluate --routes town05-long-like --agent pcsg --checkpoint RUN/best --seeds 3 --out runs/pcsg --workers 2",
            "pcsg-bench evaluate --routes smoke --agent my_pkg.my_agent:MyAgent --out runs/mine --video",
            "pcsg-bench evaluate --routes town05-long-like --agent expert --out runs/expert --resume",
            "pcsg-bench evaluate --routes heldout.json --agent expert --out runs/expert-heldout",
        ),
    )
    ev.add_argument(
        "--routes",
        default="town05-long-like",
        help="route suite, name or suite file (default: town05-long-like)",
    )
    ev.add_argument(
        "--agent",
        required=True,
        help="expert, random, no-rules, pcsg, late_fusion, or module:Class",
    )
    ev.add_argument("--checkpoint", default=None, help="checkpoint directory of a learned agent")
    ev.add_argument("--seeds", type=_positive_int, default=1, help="evaluation seeds (default 1)")
    ev.add_argument("--out", required=True, help="output directory (results.json, videos/)")
    ev.add_argument("--workers", type=_positive_int, default=1, help="parallel workers (default 1)")
    ev.add_argument(
        "--resume", action="store_true", help="continue an interrupted evaluation in --out"
    )
    ev.add_argument("--video", action="store_true", help="write an mp4 per route and seed")
    ev.add_argument(
        "--route", action="append", default=None, help="only this route id (repeatable)"
    )
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_evaluate)

    lb = sub.add_parser(
        "leaderboard",
        help="compare evaluations: tables, plots, per-route maps",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench leaderboard runs/expert runs/no-rules runs/random --out report",
            "pcsg-bench leaderboard runs/* --out report --maps",
        ),
    )
    lb.add_argument("dirs", nargs="+", help="evaluation directories (each with a results.json)")
    lb.add_argument("--out", required=True, help="report directory")
    lb.add_argument(
        "--maps", action="store_true", help="also draw a map of each route's infractions"
    )
    lb.set_defaults(func=_cmd_leaderboard)

    col = sub.add_parser(
        "collect",
        help="record an expert dataset (sensors + labels at 2 Hz)",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench collect --suite training --episodes 20 --out data/small --sensors small",
            "pcsg-bench collect --suite training --frames 2000 --out data/small --workers 2",
            "pcsg-bench collect --suite training --towns town01-like town02-like --episodes 10 --out data/t12",
            "pcsg-bench collect --suite training --episodes 20 --out data/small --resume",
        ),
    )
    col.add_argument("--suite", default="training", help="route suite (default: training)")
    col.add_argument("--towns", nargs="+", default=None, help="only routes in these towns")
    size = col.add_mutually_exclusive_group(required=True)
    size.add_argument("--episodes", type=_positive_int, help="number of episodes")
    size.add_argument(
        "--frames", type=_positive_int, help="stop once this many frames are recorded"
    )
    col.add_argument("--out", required=True, help="dataset directory")
    col.add_argument(
        "--sensors",
        default="small",
        choices=["paper", "small"],
        help="sensor preset (default small)",
    )
    col.add_argument(
        "--workers", type=_positive_int, default=1, help="parallel workers (default 1)"
    )
    col.add_argument("--seed", type=int, default=0, help="collection seed (default 0)")
    col.add_argument(
        "--noise", type=float, default=0.0, help="DART noise std on executed controls (default 0)"
    )
    col.add_argument(
        "--rule-violation-rate",
        type=float,
        default=0.0,
        help="probability the expert runs a junction's light or stop sign (default 0)",
    )
    col.add_argument(
        "--drop-infractions", action="store_true", help="skip episodes with expert infractions"
    )
    col.add_argument(
        "--resume", action="store_true", help="continue an interrupted collection in --out"
    )
    col.add_argument("--quiet", action="store_true", help="no progress bar")
    col.set_defaults(func=_cmd_collect)

    tr = sub.add_parser(
        "train",
        help="train P-CSG or LateFusion on a dataset (CPU or GPU)",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench train --agent pcsg --data data/small --preset small --epochs 10 --out runs/pcsg",
            "pcsg-bench train --agent pcsg --data data/small --no-penalty --out runs/pcsg-nopen",
            "pcsg-bench train --agent pcsg --data data/small --no-csg --out runs/pcsg-nocsg",
            "pcsg-bench train --agent pcsg --data data/small --lambda-red 0.7 --out runs/pcsg-l07",
            "pcsg-bench train --agent late_fusion --data data/small --out runs/lf",
            "pcsg-bench train --agent pcsg --data data/small --epochs 20 --out runs/pcsg --resume",
        ),
    )
    from pcsg_bench.agents.training import add_train_arguments

    add_train_arguments(tr)
    tr.set_defaults(func=_cmd_train)

    rd = sub.add_parser(
        "render",
        help="video or PNG snapshots of a route with its sensors",
        formatter_class=_formatter,
        epilog=_examples(
            "pcsg-bench render --route smoke/stop-right --out run.mp4",
            "pcsg-bench render --route town05-long-like/00 --frame 860 --out frames/",
            "pcsg-bench render --route smoke/signal-left --agent expert --sensors small --out run.mp4",
            "pcsg-bench render --suite heldout.json --route heldout/01 --out run.mp4",
        ),
    )
    rd.add_argument("--route", default=None, help="route id (or a suite: its first route)")
    rd.add_argument("--suite", default=None, help="the route's suite (name or suite file)")
    rd.add_argument("--out", required=True, help="an .mp4 path, or a folder with --frame")
    rd.add_argument(
        "--frame", type=int, default=None, help="write PNGs of this frame (steps after reset)"
    )
    rd.add_argument("--agent", default="expert", help="who drives (default expert)")
    rd.add_argument("--sensors", default="paper", choices=["paper", "small"], help="sensor preset")
    rd.add_argument("--seed", type=int, default=0, help="reset seed (default 0)")
    rd.add_argument(
        "--max-steps", type=_positive_int, default=None, help="stop the video after this many steps"
    )
    rd.set_defaults(func=_cmd_render)

    ds = sub.add_parser(
        "dataset",
        help="inspect datasets",
        formatter_class=_formatter,
        epilog=_examples("pcsg-bench dataset info data/small"),
    )
    dsub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    dinfo = dsub.add_parser(
        "info",
        help="schema and totals of a dataset",
        formatter_class=_formatter,
        epilog=_examples("pcsg-bench dataset info data/small"),
    )
    dinfo.add_argument("dir", help="dataset directory")
    dinfo.set_defaults(func=_cmd_dataset_info)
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
