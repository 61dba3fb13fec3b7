"""``pcsg-bench dataset info`` and ``dataset verify``: the schema and totals of a dataset, and a
check of every file in it."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.common import CLIError, add_command, add_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dataset info`` and ``dataset verify``."""
    dsub = add_group(
        sub,
        "dataset",
        "inspect and check datasets",
        ["pcsg-bench dataset info data/small", "pcsg-bench dataset verify data/small"],
    )
    dinfo = add_command(
        dsub,
        "info",
        "schema and totals of a dataset",
        ["pcsg-bench dataset info data/small", "pcsg-bench dataset info data/small --verify"],
        _cmd_dataset_info,
    )
    dinfo.add_argument("dir", help="dataset directory")
    dinfo.add_argument(
        "--verify", action="store_true", help="also check every file (as `dataset verify`)"
    )
    dverify = add_command(
        dsub,
        "verify",
        "check every episode file, stats.json and collection.json; exit 2 if any is broken",
        ["pcsg-bench dataset verify data/small"],
        _cmd_dataset_verify,
    )
    dverify.add_argument("dir", help="dataset directory")


def _cmd_dataset_info(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import dataset_info

    print(dataset_info(args.dir))
    if args.verify:
        _cmd_dataset_verify(args)


def _cmd_dataset_verify(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import verify_dataset

    report = verify_dataset(args.dir)
    for problem in report.problems:
        print(problem)
    if not report.ok:
        raise CLIError(report.summary())
    print(report.summary())
