"""``SB3Agent``: any stable-baselines3 model trained on the RL view, as a benchmark agent.

``pcsg-bench evaluate --agent sb3 --checkpoint RUN/model.zip`` (or ``RUN``, or any checkpoint
zip of the run). The RL view the policy was trained on (:class:`~pcsg_bench.rl.env_config.RLEnvConfig`)
and the algorithm are read from the zip itself (the ``pcsg_rl_env`` and ``pcsg_rl_algo`` entries
:func:`~pcsg_bench.rl.training.train_rl` stores in SB3's ``data``), or else from the
``rl_env.json`` beside it, so the agent rebuilds exactly the observation and action mapping of
training. Actions are the policy's deterministic (mean) actions.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent
from pcsg_bench.rl.actions import ActionAdapter
from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.observation import ObservationAdapter

__all__ = ["ALGORITHMS", "ENV_CONFIG_FILE", "MODEL_FILE", "SB3Agent", "algorithm_class"]

#: The SB3 algorithms ``rl train`` offers (and ``SB3Agent`` loads), by name.
ALGORITHMS = ("ppo", "sac")
#: The final model of a run folder.
MODEL_FILE = "model.zip"
#: The RL view beside a model (the zip holds it too).
ENV_CONFIG_FILE = "rl_env.json"
#: Keys of the RL metadata in SB3's saved ``data``.
ENV_KEY, ALGO_KEY = "pcsg_rl_env", "pcsg_rl_algo"


def algorithm_class(name: str) -> type:
    """The SB3 class of an algorithm name ("ppo", "sac")."""
    import stable_baselines3

    if name not in ALGORITHMS:
        raise ValueError(f"unknown RL algorithm {name!r}; choose one of {ALGORITHMS}")
    return getattr(stable_baselines3, name.upper())


def _model_path(checkpoint: str | os.PathLike) -> Path:
    path = Path(checkpoint)
    if path.is_dir():
        path = path / MODEL_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"no SB3 model at {checkpoint} (give a model.zip or a run folder from "
            "pcsg-bench rl train)"
        )
    return path


def read_rl_metadata(checkpoint: str | os.PathLike) -> tuple[RLEnvConfig, str]:
    """The RL view and algorithm name a saved model was trained with.

    Raises:
        FileNotFoundError: No model at ``checkpoint``.
        ValueError: A zip that is not an SB3 model, or one without the RL view.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    path = _model_path(checkpoint)
    try:
        data, _, _ = load_from_zip_file(path, device="cpu", load_data=True)
    except Exception as exc:  # SB3 raises ValueError, KeyError, BadZipFile ... for a bad file
        raise ValueError(f"{path} is not a stable-baselines3 model: {exc}") from exc
    env, algo = (data or {}).get(ENV_KEY), (data or {}).get(ALGO_KEY)
    beside = path.parent / ENV_CONFIG_FILE
    if env is None and beside.is_file():
        meta = json.loads(beside.read_text())
        env, algo = meta.get("env"), meta.get("algo")
    if env is None or algo is None:
        raise ValueError(
            f"{path} records no RL view: train it with pcsg-bench rl train, or put an "
            f"{ENV_CONFIG_FILE} ({{'env': RLEnvConfig fields, 'algo': 'ppo'}}) beside it"
        )
    return RLEnvConfig.from_dict(env), algo


class SB3Agent(Agent):
    """A stable-baselines3 policy driving through the RL view.

    Args:
        checkpoint: An SB3 ``.zip`` or a run folder holding ``model.zip`` (required, so
            ``evaluate --agent sb3`` without ``--checkpoint`` is refused before any work).
        device: Torch device of the policy.

    :meth:`from_model` wraps a model in memory instead (the evaluation during training).
    """

    name = "sb3"

    def __init__(self, checkpoint: str | os.PathLike, device: str = "cpu") -> None:
        env_config, algo = read_rl_metadata(checkpoint)
        try:
            model = algorithm_class(algo).load(_model_path(checkpoint), device=device)
        except RuntimeError as exc:  # torch: the saved weights do not fit the policy
            first = str(exc).strip().splitlines()[0]
            raise ValueError(
                f"cannot load {checkpoint}: its weights do not fit this version's policy "
                f"network (trained with another pcsg_bench.rl.features?): {first}"
            ) from exc
        self._setup(model, env_config)

    @classmethod
    def from_model(cls, model: Any, env_config: RLEnvConfig) -> SB3Agent:
        """An agent driving ``model`` (in memory) through the RL view it was trained on."""
        agent = cls.__new__(cls)
        agent._setup(model, env_config)
        return agent

    def _setup(self, model: Any, env_config: RLEnvConfig) -> None:
        self.model = model
        self.env_config = env_config
        self.sensors = env_config.sensors
        self.observations = ObservationAdapter(env_config)
        self.actions = ActionAdapter(env_config)
        self._started = False

    def reset(self, route_info: dict) -> None:
        self._started = False

    def act(self, obs: dict) -> np.ndarray:
        rl_obs = self.observations.step(obs) if self._started else self.observations.reset(obs)
        self._started = True
        action, _ = self.model.predict(rl_obs, deterministic=True)
        return self.actions(action)
