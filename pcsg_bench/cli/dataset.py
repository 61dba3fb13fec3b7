"""``pcsg-bench dataset info``: the schema and totals of a dataset."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.common import add_command, add_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dataset info``."""
    dsub = add_group(sub, "dataset", "inspect datasets", ["pcsg-bench dataset info data/small"])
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
