"""``pcsg-bench dataset info``: the schema and totals of a dataset."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.common import add_command

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dataset info``."""
    ds = add_command(sub, "dataset", "inspect datasets", ["pcsg-bench dataset info data/small"])
    dsub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    dinfo = add_command(
        dsub,
        "info",
        "schema and totals of a dataset",
        ["pcsg-bench dataset info data/small"],
        _cmd_dataset_info,
    )
    dinfo.add_argument("dir", help="dataset directory")


def _cmd_dataset_info(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import dataset_info

    print(dataset_info(args.dir))
