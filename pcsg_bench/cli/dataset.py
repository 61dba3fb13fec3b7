"""``pcsg-bench dataset info``, ``dataset verify`` and ``dataset export``: the schema and totals of
a dataset, a check of every file in it, and its export for offline RL (Minari)."""

from __future__ import annotations

import argparse

from pcsg_bench.cli.common import CLIError, add_command, add_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dataset info``, ``dataset verify`` and ``dataset export``."""
    dsub = add_group(
        sub,
        "dataset",
        "inspect, check and export datasets",
        [
            "pcsg-bench dataset info data/small",
            "pcsg-bench dataset verify data/small",
            "pcsg-bench dataset export data/small --format minari --out pcsg/training-small-v0",
            "pcsg-bench dataset merge data/expert data/dagger1 --out data/expert+dagger1",
        ],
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
    dmerge = add_command(
        dsub,
        "merge",
        "one dataset holding the episodes of several (hard links; e.g. expert + on-policy data)",
        [
            "pcsg-bench dataset merge data/expert data/dagger1 --out data/expert+dagger1",
            "pcsg-bench collect --suite training-scenarios --frames 10000 --policy runs/pcsg/best "
            "--seed 1 --out data/dagger1",
        ],
        _cmd_dataset_merge,
    )
    dmerge.add_argument("dirs", nargs="+", help="the dataset directories to merge (two or more)")
    dmerge.add_argument("--out", required=True, help="the new dataset directory")
    _register_export(dsub)


def _register_export(dsub: argparse._SubParsersAction) -> None:
    dexport = add_command(
        dsub,
        "export",
        "write a dataset recorded with rewards as a Minari dataset (offline RL)",
        [
            "pcsg-bench dataset export data/small --format minari --out pcsg/training-small-v0",
            "MINARI_DATASETS_PATH=minari pcsg-bench dataset export data/small --format minari "
            "--out pcsg/training-small-v1",
            "python -c \"import minari; print(minari.load_dataset('pcsg/training-small-v0'))\"",
        ],
        _cmd_dataset_export,
        description=(
            "Write a dataset as a Minari dataset: 2 Hz transitions of the recorded observations, "
            "the executed actions, the env rewards summed between frames, the end flags and the "
            "labels as infos. The dataset must be recorded with rewards (pcsg-bench collect, "
            'dataset format 3). Needs minari: pip install "pcsg-bench[minari]".'
        ),
    )
    dexport.add_argument("dir", help="dataset directory")
    dexport.add_argument(
        "--format", choices=["minari"], required=True, help="export format (minari)"
    )
    dexport.add_argument(
        "--out",
        required=True,
        metavar="ID",
        help="Minari dataset id namespace/name-vN (e.g. pcsg/training-small-v0), created under "
        "MINARI_DATASETS_PATH (default ~/.minari/datasets); an existing id is refused",
    )


def _cmd_dataset_info(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import dataset_info

    print(dataset_info(args.dir))
    if args.verify:
        _cmd_dataset_verify(args)


def _cmd_dataset_merge(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset.merge import merge_datasets

    try:
        info = merge_datasets(args.dirs, args.out)
    except (ValueError, FileExistsError) as e:
        raise CLIError(str(e)) from e
    totals = info["totals"]
    print(f"{args.out}: {totals['episodes']} episodes, {totals['frames']} frames")


def _cmd_dataset_verify(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset import verify_dataset

    report = verify_dataset(args.dir)
    for problem in report.problems:
        print(problem)
    if not report.ok:
        raise CLIError(report.summary())
    print(report.summary())


def _cmd_dataset_export(args: argparse.Namespace) -> None:
    from pcsg_bench.dataset.minari_export import MINARI_INSTALL, export_minari

    try:
        import minari  # noqa: F401
    except ImportError as exc:
        raise CLIError(MINARI_INSTALL) from exc
    done = export_minari(args.dir, args.out)
    skipped = f", {done.skipped} episode(s) of one frame skipped" if done.skipped else ""
    print(
        f"wrote Minari dataset {done.dataset_id} ({done.episodes} episodes, {done.steps} "
        f"transitions{skipped}) to {done.path}; read it with minari.load_dataset({done.dataset_id!r})"
    )
