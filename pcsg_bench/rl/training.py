"""``train_rl``: PPO or SAC on ``PCSGUrban-v0`` through the RL view, resumable.

A run folder holds ``config.json`` (the :class:`~pcsg_bench.rl.train_config.RLTrainConfig`),
``model.zip`` (the final model) with ``rl_env.json`` beside it, ``best/model.zip`` (best
evaluation driving score), ``checkpoints/step_N.zip``, ``evaluations.jsonl``, ``metrics.jsonl``
(SB3's logged values, one line per rollout) and ``tb/`` (TensorBoard:
``tensorboard --logdir RUN/tb``).

``resume`` continues from the newest checkpoint with the stored config (only ``steps`` may grow);
the environments start fresh episodes, so a resumed run is not step-for-step the uninterrupted one.
"""

from __future__ import annotations

import functools
import logging
import shutil
from pathlib import Path
from typing import Any

from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.core.resume_note import note_nothing_to_resume
from pcsg_bench.rl.agent import MODEL_FILE, algorithm_class
from pcsg_bench.rl.callbacks import (
    EVALUATIONS_FILE,
    AtomicCheckpointCallback,
    DrivingEvalCallback,
    EpisodeStatsCallback,
    latest_checkpoint,
    save_model,
)
from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.train_config import RLTrainConfig
from pcsg_bench.rl.wrappers import make_rl_env

__all__ = ["CONFIG_FILE", "make_training_envs", "train_rl"]

CONFIG_FILE = "config.json"
METRICS_FILE = "metrics.jsonl"
TENSORBOARD_DIR = "tb"
#: What a run killed before its first checkpoint leaves and its restart rewrites.
RESTART_LOGS = (METRICS_FILE, TENSORBOARD_DIR, EVALUATIONS_FILE, "best")
log = logging.getLogger(__name__)


def train_rl(config: RLTrainConfig) -> Path:
    """Train (or resume) an RL run; returns the path of the final ``model.zip``.

    Raises:
        FileExistsError: ``out`` holds a run and ``resume`` is False.
        ValueError: ``resume`` with a config that differs from the stored one (beyond
            ``steps``). ``resume`` with nothing to resume starts a new run, with a note.
        OutputLockedError: Another process is writing into ``out``.
        ValueError: ... or SAC's replay buffer would not fit in this machine's available memory.
    """
    import torch

    from pcsg_bench.core.locks import output_lock

    if config.algo == "sac":
        check_buffer_memory(config)  # before the run folder exists
    threads = torch.get_num_threads()
    try:
        with output_lock(config.out, "RL training") as out:
            return _train_locked(config, out)
    finally:
        torch.set_num_threads(threads)


def _train_locked(config: RLTrainConfig, out: Path) -> Path:
    """The body of :func:`train_rl`, top to bottom (the caller restores the thread count)."""
    import torch

    start = _check_run_folder(config, out)
    write_json_atomic(out / CONFIG_FILE, config.to_dict())
    env_config = config.env_config()
    if config.threads is not None:
        torch.set_num_threads(config.threads)

    # 1. The training envs: env i resets first with seed + i, then draws routes on.
    venv = make_training_envs(config, env_config)
    try:
        model = _learn(config, env_config, venv, start, out)
    finally:
        venv.close()
    # 5. The final model.
    path = save_model(model, env_config, config.algo, out / MODEL_FILE)
    log.info("trained %d steps: %s", model.num_timesteps, path)
    return path


def replay_buffer_bytes(config: RLTrainConfig) -> int:
    """Memory of a full SAC replay buffer [bytes]: every transition stores its observation and
    the next one (SB3's ``DictReplayBuffer``), plus the action, reward and done flag."""
    import numpy as np

    from pcsg_bench.rl.observation import ObservationAdapter

    space = ObservationAdapter(config.env_config()).observation_space
    per_obs = sum(int(np.prod(s.shape)) * np.dtype(s.dtype).itemsize for s in space.spaces.values())
    return config.buffer_size * (2 * per_obs + 4 * 4)


def check_buffer_memory(config: RLTrainConfig) -> None:
    """Refuse a replay buffer larger than the memory this machine has available now.

    Raises:
        ValueError: One line with both sizes (the run folder is not created).
    """
    need = replay_buffer_bytes(config)
    free = available_memory()
    if free is not None and need > free:
        raise ValueError(
            f"--buffer-size {config.buffer_size:,} needs {need / 2**30:.1f} GiB for SAC's replay "
            f"buffer, this machine has {free / 2**30:.1f} GiB available: give a smaller "
            "--buffer-size"
        )


def available_memory() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` [bytes]; None where the system does not tell."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _learn(
    config: RLTrainConfig, env_config: RLEnvConfig, venv: Any, start: Path | None, out: Path
) -> Any:
    """Steps 2-4 of a run: build or load the model, attach logs and callbacks, learn."""
    # 2. The model: new, or the newest checkpoint with its step count.
    algo = algorithm_class(config.algo)
    if start is None:
        model = _new_model(config, venv)
    else:
        model = algo.load(start, env=venv, device=config.device)
        _load_replay_buffer(model, start.parent)
        log.info("resuming %s from %s (step %d)", config.algo, start, model.num_timesteps)
    model.set_logger(_run_logger(out))
    # 3. Checkpoints, the driving-score evaluation, episode statistics.
    callbacks = [EpisodeStatsCallback()]
    checkpoints = AtomicCheckpointCallback(
        out, config.checkpoint_every or config.steps, env_config, config.algo
    )
    callbacks.append(checkpoints)
    if config.eval_every:
        callbacks.append(
            DrivingEvalCallback(
                out,
                config.eval_suite,
                config.eval_every,
                config.eval_episodes,
                config.seed,
                env_config,
                config.algo,
            )
        )
    # 4. Learn the remaining steps.
    remaining = config.steps - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            callback=callbacks,
            reset_num_timesteps=start is None,
            progress_bar=config.progress,
        )
    model.logger.close()  # flush the TensorBoard and metrics files
    return model


def make_training_envs(config: RLTrainConfig, env_config: RLEnvConfig) -> Any:
    """The SB3 vector env of a run: ``config.envs`` wrapped, monitored ``PCSGUrban-v0`` envs."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kind = config.vec
    if kind == "auto":
        kind = "subproc" if config.sensors is not None and config.envs > 1 else "dummy"
    return make_vec_env(
        functools.partial(make_rl_env, env_config, config.suite, True),
        n_envs=config.envs,
        seed=config.seed,
        vec_env_cls=SubprocVecEnv if kind == "subproc" else DummyVecEnv,
        monitor_kwargs={"info_keywords": ("route_completion",)},
    )


def _new_model(config: RLTrainConfig, venv: Any) -> Any:
    from pcsg_bench.rl.features import UrbanFeaturesExtractor

    policy_kwargs = {"features_extractor_class": UrbanFeaturesExtractor}
    common = {
        "learning_rate": config.learning_rate,
        "batch_size": config.batch_size,
        "gamma": config.gamma,
        "seed": config.seed,
        "device": config.device,
        "policy_kwargs": policy_kwargs,
        "verbose": 0,
    }
    if config.algo == "ppo":
        extra = {"n_steps": config.n_steps, "n_epochs": config.n_epochs}
        policy_kwargs["log_std_init"] = config.log_std_init
    else:
        extra = {"buffer_size": config.buffer_size, "learning_starts": config.learning_starts}
    return algorithm_class(config.algo)("MultiInputPolicy", venv, **common, **extra)


def _check_run_folder(config: RLTrainConfig, out: Path) -> Path | None:
    """The checkpoint to resume from (None for a new run), after checking ``out``."""
    stored = out / CONFIG_FILE
    if not config.resume:
        if stored.exists():
            raise FileExistsError(f"{out} already holds an RL run: pass --resume to continue it")
        return None
    if not stored.exists():
        note_nothing_to_resume(out, "RL run", f"no {CONFIG_FILE}")
        return None
    import json

    differences = config.resume_differences(RLTrainConfig.from_dict(json.loads(stored.read_text())))
    if differences:
        raise ValueError(f"--resume with another config than {stored}: {'; '.join(differences)}")
    found = latest_checkpoint(out)
    if found is None:
        # Killed before its first checkpoint: the same run starts again from step 0, without
        # the logs of the attempt (they would be repeated).
        note_nothing_to_resume(out, "RL run", "no checkpoint was saved yet")
        for name in RESTART_LOGS:
            path = out / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
        return None
    return found[1]


def _load_replay_buffer(model: Any, folder: Path) -> None:
    from pcsg_bench.rl.callbacks import REPLAY_BUFFER_FILE

    buffer = folder / REPLAY_BUFFER_FILE
    if hasattr(model, "replay_buffer") and buffer.is_file():
        model.load_replay_buffer(buffer)


def _run_logger(out: Path) -> Any:
    """SB3's logger writing metrics.jsonl, TensorBoard and the log lines (all appending)."""
    from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat

    from pcsg_bench.rl.log_output import JsonLinesOutputFormat, LoggingOutputFormat

    formats = [
        JsonLinesOutputFormat(out / METRICS_FILE),
        TensorBoardOutputFormat(str(out / TENSORBOARD_DIR)),
        LoggingOutputFormat(log),
    ]
    return Logger(str(out), formats)
