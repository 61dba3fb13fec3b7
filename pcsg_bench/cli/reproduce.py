"""``pcsg-bench reproduce``: the paper's Tables I–III on this benchmark, one protocol."""

from __future__ import annotations

import argparse
import time

from pcsg_bench.cli.common import add_command
from pcsg_bench.cli.logs import is_quiet
from pcsg_bench.cli.paths import check_output

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``reproduce``."""
    from pcsg_bench.reproduce.models import REPRO_MODELS
    from pcsg_bench.reproduce.protocol import PROTOCOLS

    cmd = add_command(
        sub,
        "reproduce",
        "collect, train and evaluate every model of the paper's Tables I-III with one budget",
        [
            "pcsg-bench reproduce --protocol cpu --out runs/repro",
            "pcsg-bench reproduce --protocol cpu --out runs/repro --resume  # after a crash or Ctrl-C",
            "pcsg-bench reproduce --protocol cpu --out runs/repro --resume --export results/repro  # commit-sized copy",
            "pcsg-bench reproduce --protocol cpu --out runs/repro --only pcsg no_penalty --resume",
            "pcsg-bench reproduce --protocol smoke --out /tmp/repro  # the whole pipeline, <= 2 min on 2 cores",
        ],
        _cmd_reproduce,
    )
    cmd.add_argument("--protocol", choices=sorted(PROTOCOLS), default="cpu", help="the budget")
    cmd.add_argument("--out", required=True, help="reproduction folder")
    cmd.add_argument(
        "--only",
        nargs="+",
        choices=[m.name for m in REPRO_MODELS],
        metavar="MODEL",
        help=f"only these models (default: all): {', '.join(m.name for m in REPRO_MODELS)}",
    )
    cmd.add_argument("--resume", action="store_true", help="continue the reproduction in --out")
    cmd.add_argument(
        "--export",
        metavar="DIR",
        help="after each finished model, copy the evidence (results, metrics, tables; no "
        "dataset or checkpoint) to DIR, in the same layout, for committing",
    )


def _cmd_reproduce(args: argparse.Namespace) -> None:
    from pcsg_bench.reproduce.driver import reproduce
    from pcsg_bench.reproduce.protocol import get_protocol

    check_output(args.out, folder=True, kind="reproduction", existing_ok=args.resume)
    if args.export:
        check_output(args.export, folder=True)
    t0 = time.perf_counter()
    tables = reproduce(
        get_protocol(args.protocol),
        args.out,
        only=tuple(args.only) if args.only else None,
        resume=args.resume,
        progress=not is_quiet(args),
        export=args.export,
    )
    print(f"tables: {tables}  ({time.perf_counter() - t0:.0f} s wall)")
