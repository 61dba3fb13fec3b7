"""The RL track: ``PCSGUrban-v0`` for stable-baselines3 (``docs/rl.md``).

* :class:`~pcsg_bench.rl.wrappers.RLWrapper` / :func:`~pcsg_bench.rl.wrappers.make_rl_env`:
  channel-first uint8 images + one vector in, ``[steer, accel]`` out
  (:class:`~pcsg_bench.rl.env_config.RLEnvConfig`);
* :class:`~pcsg_bench.rl.features.UrbanFeaturesExtractor`: the SB3 features extractor;
* :func:`~pcsg_bench.rl.training.train_rl`: ``pcsg-bench rl train`` (PPO, SAC);
* :class:`~pcsg_bench.rl.agent.SB3Agent`: ``--agent sb3 --checkpoint RUN/model.zip``.

These names are also importable from the package itself (``from pcsg_bench.rl import
make_rl_env, RLEnvConfig``), lazily: importing the package imports nothing heavy by itself.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the submodule that defines it (imported on first access, PEP 562).
_EXPORTS = {
    "RLEnvConfig": "pcsg_bench.rl.env_config",
    "RLWrapper": "pcsg_bench.rl.wrappers",
    "make_rl_env": "pcsg_bench.rl.wrappers",
    "UrbanFeaturesExtractor": "pcsg_bench.rl.features",
    "train_rl": "pcsg_bench.rl.training",
    "SB3Agent": "pcsg_bench.rl.agent",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'pcsg_bench.rl' has no attribute {name!r}")
