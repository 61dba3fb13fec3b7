"""Registers the benchmark's environments with Gymnasium (idempotent)."""

from __future__ import annotations

import gymnasium as gym

ENV_IDS = ("PCSGUrban-v0",)
# ``gym.make_vec`` builds this one when no ``vectorization_mode`` (or "vector_entry_point") is asked.
VECTOR_ENTRY_POINT = "pcsg_bench.envs.vector_env:PCSGUrbanVectorEnv"


def register_envs() -> None:
    """Register every pcsg-bench env id with Gymnasium once per process."""
    for env_id in ENV_IDS:
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="pcsg_bench.envs.urban_env:PCSGUrbanEnv",
            vector_entry_point=VECTOR_ENTRY_POINT,
        )
