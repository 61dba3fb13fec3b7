"""``pcsg-bench collect``: record an expert dataset (sensors and labels at 2 Hz)."""

from __future__ import annotations

import argparse
import logging
import time

from pcsg_bench.cli.backend_flags import BACKEND_FLAGS, check_backend
from pcsg_bench.cli.common import add_command, positive_int, seed_int
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args
from pcsg_bench.cli.logs import is_quiet
from pcsg_bench.cli.paths import check_output
from pcsg_bench.envs.sensors.presets import SENSOR_PRESETS
from pcsg_bench.expert.recorder import CollectConfig

__all__ = ["register"]

log = logging.getLogger(__name__)

#: How the CollectConfig fields differ on the command line.
COLLECT_FLAGS = {
    "episodes": Flag(type=positive_int),
    "frames": Flag(type=positive_int),
    "sensors": Flag(choices=sorted(SENSOR_PRESETS)),
    "workers": Flag(type=positive_int),
    **BACKEND_FLAGS,
    "seed": Flag(type=seed_int),
}
#: Fields set from Python only (the env's traffic densities).
COLLECT_LIBRARY_ONLY = ("vehicle_density", "pedestrian_density")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``collect``."""
    col = add_command(
        sub,
        "collect",
        "record an expert dataset (sensors + labels at 2 Hz)",
        [
            "pcsg-bench collect --suite training --episodes 20 --out data/small --sensors small",
            "pcsg-bench collect --suite training --frames 2000 --out data/small --workers 2",
            "pcsg-bench collect --suite training --towns town01-like town02-like --episodes 10 --out data/t12",
            "pcsg-bench collect --suite training --episodes 20 --out data/small --resume",
            "pcsg-bench collect --suite training --frames 200000 --out /shared/data/big --backend ray --ray-address auto --workers 64",
            "pcsg-bench collect --suite training --episodes 20 --out data/extra --extra-labels",
            "pcsg-bench collect --suite training-scenarios --frames 30000 --out data/recovery "
            "--recovery-rate 0.5",
            "pcsg-bench collect --suite training-scenarios --frames 10000 --out data/dagger1 "
            "--policy runs/pcsg/best --beta 0.3",
        ],
        _cmd_collect,
    )
    add_config_arguments(
        col,
        CollectConfig,
        flags=COLLECT_FLAGS,
        exclude=COLLECT_LIBRARY_ONLY,
        one_of=[("episodes", "frames")],
    )


def _cmd_collect(args: argparse.Namespace) -> None:
    from pcsg_bench.expert.recorder import collect

    config = config_from_args(CollectConfig, args)
    check_output(config.out, folder=True, kind="dataset", existing_ok=config.resume)
    check_backend(config.backend)
    t0 = time.perf_counter()
    info = collect(config, progress=not is_quiet(args))
    wall = time.perf_counter() - t0
    totals = info.get("totals", {})
    print(
        f"dataset {args.out}: {totals.get('episodes', '?')} episodes, {totals.get('frames', '?')} frames, "
        f"{totals.get('flagged_episodes', 0)} flagged with infractions, {wall:.0f} s wall"
    )
