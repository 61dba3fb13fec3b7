"""``pcsg-bench evaluate`` (score an agent on a suite) and ``leaderboard`` (compare scores)."""

from __future__ import annotations

import argparse
import logging
import time

from pcsg_bench.cli.agent_checks import check_agent
from pcsg_bench.cli.backend_flags import BACKEND_FLAGS, check_backend
from pcsg_bench.cli.common import add_command, positive_int
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args
from pcsg_bench.cli.logs import is_quiet
from pcsg_bench.cli.paths import check_output
from pcsg_bench.leaderboard.evaluator import EvalConfig

__all__ = ["register"]

log = logging.getLogger(__name__)

#: How the EvalConfig fields differ on the command line.
EVAL_FLAGS = {
    "seeds": Flag(type=positive_int),
    "workers": Flag(type=positive_int),
    **BACKEND_FLAGS,
    "route_ids": Flag(name="--route", action="append", help="only this route id (repeatable)"),
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``evaluate`` and ``leaderboard``."""
    ev = add_command(
        sub,
        "evaluate",
        "score an agent on a route suite (CARLA leaderboard metrics)",
        [
            "pcsg-bench evaluate --routes town05-long-like --agent expert --seeds 1 --out runs/expert",
            "pcsg-bench evaluate --routes town05-long-like --agent pcsg --checkpoint RUN/best --seeds 3 --out runs/pcsg --workers 2",
            "pcsg-bench evaluate --routes town05-long-like --agent pcsg --checkpoint RUN/last --seeds 3 --out runs/pcsg-last --label pcsg-last",
            "pcsg-bench evaluate --routes town05-long-like --agent pcsg --creep --seeds 3 --out runs/pcsg-creep --workers 2  # the shipped P-CSG, creeping when stuck",
            "pcsg-bench evaluate --routes smoke --agent my_agent:MyAgent --out runs/mine --video  # my_agent.py in this folder",
            "pcsg-bench evaluate --routes town05-long-like --agent expert --out runs/expert --resume",
            "pcsg-bench evaluate --routes town05-long-like --agent expert --seeds 3 --out runs/expert --backend ray --workers 8  # a local Ray instance",
            "pcsg-bench evaluate --routes town05-long-like --agent pcsg --checkpoint RUN/best --seeds 3 --out runs/pcsg --backend ray --ray-address auto --workers 64  # a running cluster",
            "pcsg-bench evaluate --routes heldout.json --agent expert --out runs/expert-heldout",
        ],
        _cmd_evaluate,
    )
    add_config_arguments(ev, EvalConfig, flags=EVAL_FLAGS, exclude=("agent_kwargs",))
    lb = add_command(
        sub,
        "leaderboard",
        "compare evaluations: tables, plots, per-route maps",
        [
            "pcsg-bench leaderboard runs/expert runs/no-rules runs/random --out report",
            "pcsg-bench leaderboard runs/pcsg runs/pcsg-last --out report  # best vs last: two rows",
            "pcsg-bench leaderboard runs/* --out report --maps",
            "pcsg-bench leaderboard runs/expert runs/expert-heldout --out report --allow-mixed",
        ],
        _cmd_leaderboard,
    )
    lb.add_argument("dirs", nargs="+", help="evaluation directories (each with a results.json)")
    lb.add_argument("--out", required=True, help="report directory")
    lb.add_argument("--force", action="store_true", help="replace the report already in --out")
    lb.add_argument(
        "--maps", action="store_true", help="also draw a map of each route's infractions"
    )
    lb.add_argument(
        "--allow-mixed",
        action="store_true",
        help="rank runs on different routes or seeds side by side (refused by default)",
    )


def _cmd_evaluate(args: argparse.Namespace) -> None:
    from pcsg_bench.leaderboard.evaluator import evaluate
    from pcsg_bench.leaderboard.report import format_table, leaderboard_table
    from pcsg_bench.leaderboard.results import load_results

    config = config_from_args(EvalConfig, args)
    check_output(config.out, folder=True, kind="evaluation", existing_ok=config.resume)
    check_agent(config.agent, config.checkpoint)
    check_backend(config.backend)
    t0 = time.perf_counter()
    path = evaluate(config, progress=not is_quiet(args))
    wall = time.perf_counter() - t0
    doc = load_results(path)
    print(format_table(leaderboard_table([doc])))
    failed = [r for r in doc.records if r.error]
    for r in failed:
        log.warning(f"agent error on {r.route_id} seed {r.seed}: {r.error}")
    print(f"results: {path}  ({len(doc.records)} route runs, {wall:.0f} s wall)")


def _cmd_leaderboard(args: argparse.Namespace) -> None:
    from pcsg_bench.leaderboard.report import format_table, make_report

    check_output(
        args.out, folder=True, kind="leaderboard report", existing_ok=args.force, again="--force"
    )
    files = make_report(
        args.dirs,
        args.out,
        route_map_fn=_route_map_fn(args.out) if args.maps else None,
        allow_mixed=args.allow_mixed,
    )
    print(format_table(list(files.rows)))
    for path in (files.markdown, files.csv, files.scores_png, files.infractions_png):
        print(path)
    if args.maps:
        print(f"{args.out}/maps/")


def _route_map_fn(out_dir: str):
    """Per-route infraction maps drawn on the town map (for ``leaderboard --maps``)."""

    def draw(record, label: str) -> None:
        from pcsg_bench.envs.render import get_map
        from pcsg_bench.envs.road.towns import get_town
        from pcsg_bench.envs.suites import get_route
        from pcsg_bench.leaderboard.report import plot_route_map, route_map_path

        route = get_route(record.suite, record.route_id)
        m = get_map(get_town(route.town))
        out = route_map_path(out_dir, record, label)  # names from the file are made safe
        title = (
            f"{label} {record.route_id} seed {record.seed}: DS {record.scores.score_composed:.1f}"
        )
        plot_route_map(out, m.image, m.world_to_pixel, route.dense, list(record.events), title)

    return draw
