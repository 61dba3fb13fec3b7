"""``pcsg-bench rl train``: PPO or SAC on ``PCSGUrban-v0`` (flags from ``RLTrainConfig``)."""

from __future__ import annotations

import argparse
import dataclasses
import logging

from pcsg_bench.cli.common import add_command, add_group, seed_int
from pcsg_bench.cli.config_flags import Flag, add_config_arguments, config_from_args
from pcsg_bench.cli.paths import check_output

__all__ = ["register"]

log = logging.getLogger(__name__)

#: ``--sensors`` values: the presets, or "none" for the measurement vector only.
NO_SENSORS = "none"


def _flags() -> dict[str, Flag]:
    from pcsg_bench.envs.sensors.presets import SENSOR_PRESETS
    from pcsg_bench.rl.agent import ALGORITHMS
    from pcsg_bench.rl.env_config import ACTION_MODES
    from pcsg_bench.rl.train_config import VEC_ENV_KINDS

    return {
        "algo": Flag(choices=ALGORITHMS),
        "sensors": Flag(
            choices=(NO_SENSORS, *sorted(SENSOR_PRESETS)),
            help="sensor preset the policy sees, or 'none' for the measurement vector only",
        ),
        "vec": Flag(choices=VEC_ENV_KINDS),
        "action": Flag(choices=ACTION_MODES),
        "seed": Flag(type=seed_int),
        "progress": Flag(help="no progress bar"),
    }


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rl train``."""
    from pcsg_bench.rl.train_config import RLTrainConfig

    rsub = add_group(
        sub,
        "rl",
        "reinforcement learning with stable-baselines3 (docs/rl.md)",
        ["pcsg-bench rl train --algo ppo --sensors small --steps 200000 --envs 2 --out runs/ppo"],
    )
    tr = add_command(
        rsub,
        "train",
        "train PPO or SAC on the training suite; evaluate with --agent sb3",
        [
            "pcsg-bench rl train --algo ppo --sensors small --steps 200000 --envs 2 --out runs/ppo",
            "pcsg-bench rl train --algo sac --sensors none --steps 100000 --out runs/sac",
            "pcsg-bench rl train --algo ppo --steps 400000 --out runs/ppo --resume",
            "tensorboard --logdir runs/ppo/tb",
            "pcsg-bench evaluate --routes town05-long-like --agent sb3 --checkpoint runs/ppo/best "
            "--seeds 3 --out runs/ppo-eval",
        ],
        _cmd_rl_train,
    )
    add_config_arguments(tr, RLTrainConfig, flags=_flags())


def _cmd_rl_train(args: argparse.Namespace) -> None:
    from pcsg_bench.rl.train_config import RLTrainConfig
    from pcsg_bench.rl.training import train_rl

    values = dict(vars(args))
    sensors = values.pop("sensors", None)
    config = config_from_args(RLTrainConfig, values)
    if sensors is not None:
        config = dataclasses.replace(config, sensors=None if sensors == NO_SENSORS else sensors)
    check_output(config.out, folder=True, kind="RL run", existing_ok=config.resume)
    model = train_rl(config)
    print(f"model: {model}")
    log.info(
        "evaluate it with: pcsg-bench evaluate --routes town05-long-like --agent sb3 "
        f"--checkpoint {model} --out runs/{config.algo}-eval"
    )
