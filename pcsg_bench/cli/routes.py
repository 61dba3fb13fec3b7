"""``pcsg-bench routes list`` and ``routes show``: suites, their routes, a route on its map."""

from __future__ import annotations

import argparse
import json
from collections import Counter

from pcsg_bench.cli.common import CLIError, add_command, add_group, positive_int
from pcsg_bench.cli.paths import check_output

__all__ = ["register", "split_route"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``routes list`` and ``routes show``."""
    rsub = add_group(
        sub,
        "routes",
        "list route suites and routes",
        ["pcsg-bench routes list", "pcsg-bench routes list --suite smoke"],
    )
    rlist = add_command(
        rsub,
        "list",
        "list suites, or the routes of one suite",
        [
            "pcsg-bench routes list",
            "pcsg-bench routes list --suite training --limit 5",
            "pcsg-bench routes list --suite heldout.json",
            "pcsg-bench routes list --suite town05-long-like --json > town05-long.json"
            "  # every scenario, its class and route metres",
        ],
        _cmd_routes_list,
    )
    rlist.add_argument("--suite", help="show the routes of this suite (name or suite file)")
    rlist.add_argument(
        "--limit", type=positive_int, default=50, help="at most this many routes (default 50)"
    )
    rlist.add_argument(
        "--json",
        action="store_true",
        help="with --suite: every route's scenarios (name, class, subtype, route metres) and "
        "the counts per class and per km, as JSON on stdout",
    )
    rshow = add_command(
        rsub,
        "show",
        "draw a route and its scenarios on the town map",
        [
            "pcsg-bench routes show town05-long-like/03 --out route.png",
            "pcsg-bench routes show smoke --out smoke0.png",
            "pcsg-bench routes show --suite heldout.json heldout/02 --out route.png",
        ],
        _cmd_routes_show,
    )
    rshow.add_argument(
        "name", nargs="?", default=None, help="route id (or a suite: its first route)"
    )
    rshow.add_argument("--suite", default=None, help="the route's suite (name or suite file)")
    rshow.add_argument("--out", required=True, help="output PNG")
    rshow.add_argument("--force", action="store_true", help="replace an existing --out image")


def _cmd_routes_list(args: argparse.Namespace) -> None:
    from pcsg_bench.envs.suites import get_suite, list_suites
    from pcsg_bench.envs.suites.audit import route_audit, suite_audit

    if args.suite is None:
        if args.json:
            raise CLIError("--json lists one suite: give --suite SUITE")
        for suite in list_suites():
            print(f"{suite.name:24s} {len(suite):5d} routes  {suite.description}")
        return
    suite = get_suite(args.suite)
    if args.json:
        print(json.dumps(suite_audit(suite, args.limit), indent=1))
        return
    print(f"{'route':28s} {'town':12s} {'length_m':>9s} {'junctions':>9s} scenarios")
    for rid in suite.route_ids[: args.limit]:
        audit = route_audit(suite, rid)
        counts = Counter(sc["class"] for sc in audit["scenarios"])
        kinds = " ".join(f"{name}:{n}" for name, n in sorted(counts.items())) or "-"
        print(
            f"{rid:28s} {audit['town']:12s} {audit['length_m']:9.1f} "
            f"{audit['junctions']:9d} {kinds}"
        )
    if len(suite) > args.limit:
        print(f"... {len(suite) - args.limit} more (use --limit)")


def _cmd_routes_show(args: argparse.Namespace) -> None:
    from pcsg_bench.envs.render import draw_route_map
    from pcsg_bench.envs.suites import get_route, get_suite

    check_output(args.out, folder=False, suffix=".png", existing_ok=args.force, again="--force")
    suite_name, route_id = split_route(args.name, args.suite)
    suite = get_suite(suite_name)
    route = get_route(suite, route_id if route_id is not None else 0)
    draw_route_map(route, args.out)
    counts = Counter(sc["name"] for sc in route.scenarios)
    kinds = ", ".join(f"{name} x{n}" for name, n in sorted(counts.items())) or "none"
    print(
        f"{route.route_id}: {route.length:.0f} m, {len(route.junctions)} junctions, scenarios: {kinds} -> {args.out}"
    )


def split_route(name: str | None, suite: str | None = None) -> tuple[str, str | None]:
    """(suite, route id or ``None`` for its first route) of a ``--route``/``routes show`` name.

    ``name`` is a suite (name or suite file), or a route id of a registered suite; with
    ``suite`` (a name or a suite file, e.g. a generated one), a route id of that suite or
    ``None``.

    Raises:
        CLIError: ``name`` is none of these (the message lists what it could be).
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
