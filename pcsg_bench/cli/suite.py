"""``pcsg-bench suite generate``: a held-out suite file, routes in a town drawn from a seed."""

from __future__ import annotations

import argparse
import logging
import time
from collections import Counter

from pcsg_bench.cli.common import CLIError, add_command, add_group, positive_int, seed_int
from pcsg_bench.cli.paths import check_output

__all__ = ["register"]

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``suite generate``."""
    ssub = add_group(
        sub,
        "suite",
        "make route suites (held-out towns and routes)",
        [
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json"
        ],
    )
    sgen = add_command(
        ssub,
        "generate",
        "a suite file: routes with scenarios in a town drawn from a seed",
        [
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --out heldout.json",
            "pcsg-bench suite generate --town-seed 7 --routes 32 --length 100-600 --name heldout-short --out short.json",
            "pcsg-bench suite generate --town-seed 7 --routes 10 --length 500-2000 --seed 3 --out heldout.json --force",
            "pcsg-bench routes list --suite heldout.json",
            "pcsg-bench evaluate --routes heldout.json --agent expert --out runs/expert-heldout",
        ],
        _cmd_suite_generate,
        description=(
            "Draw a town from --town-seed (grid, lanes, junction controls, props), pick --routes\n"
            "routes of --length metres spread over it with scenarios (S1, S3, S4, S7-S10, as\n"
            "town05-long-like) and write them with the town's spec to a JSON suite file, usable\n"
            "wherever a suite name is (evaluate --routes, routes list --suite, drive --suite)."
        ),
    )
    sgen.add_argument(
        "--town-seed", type=seed_int, required=True, help="seed of the town (named gen-SEED)"
    )
    sgen.add_argument("--routes", type=positive_int, required=True, help="number of routes")
    sgen.add_argument(
        "--length", type=length_range, required=True, help="route lengths A-B in metres"
    )
    sgen.add_argument("--out", required=True, help="the suite file to write (.json)")
    sgen.add_argument(
        "--name", default=None, help="suite name, the route ids' prefix (default from the args)"
    )
    sgen.add_argument(
        "--seed",
        type=seed_int,
        default=None,
        help="seed of the route search (default: --town-seed)",
    )
    sgen.add_argument("--force", action="store_true", help="overwrite an existing --out file")


def length_range(text: str) -> tuple[float, float]:
    """An argparse type: ``A-B`` metres (order and range are checked by the generator)."""
    parts = text.split("-")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a length range A-B in metres (e.g. 300-600), got {text!r}"
        ) from None


def _cmd_suite_generate(args: argparse.Namespace) -> None:
    from pcsg_bench.envs.suites.files import save_suite
    from pcsg_bench.envs.suites.generation import generate_suite

    out = check_output(
        args.out, folder=False, suffix=".json", existing_ok=args.force, again="--force"
    )
    if not out.parent.is_dir():
        raise CLIError(f"--out folder {out.parent} does not exist")
    t0 = time.perf_counter()
    generated = generate_suite(
        args.town_seed, args.routes, args.length, name=args.name, seed=args.seed
    )
    save_suite(out, generated)
    _print_generated(generated, out, time.perf_counter() - t0)


def _print_generated(generated, out, wall: float) -> None:
    """The summary of a generated suite: its town, its routes, how to evaluate on it."""
    from pcsg_bench.envs.road.routes import build_route
    from pcsg_bench.envs.road.town import CONTROL_KINDS
    from pcsg_bench.envs.road.towns import get_town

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
        counts = Counter(sc["name"] for sc in r.scenarios)
        kinds = " ".join(f"{name}:{n}" for name, n in sorted(counts.items())) or "-"
        print(f"{r.route_id:32s} {r.length:9.1f} {len(r.junctions):9d} {kinds}")
    log.info(
        f"evaluate on it: pcsg-bench evaluate --routes {out} --agent expert --out runs/heldout"
    )
