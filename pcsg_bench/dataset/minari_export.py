"""Export a pcsg-bench dataset as a `Minari <https://minari.farama.org>`_ dataset for offline RL.

Each recorded episode of ``n`` frames becomes one Minari episode of ``n - 1`` transitions at the
recording rate (2 Hz):

* ``observations``: the ``n`` frames' observation features (``rgb``, ``lidar_bev``,
  ``measurements``, ``target_point``, ``command``) in the env's own observation space
  (:func:`observation_space`);
* ``actions``: the ``action`` executed at each of the first ``n - 1`` frames (``Box`` of
  ``[steer, throttle, brake]``); the expert acts at 10 Hz, so this is the first of the five
  controls between two frames (the expert's clean ``control`` is in ``infos``);
* ``rewards``: the env reward the simulation paid from each frame to the next (``reward``);
* ``terminations``: all false and ``truncations``: true on the last transition only. The recorder
  stores no frame for the last 2 s of an episode (their waypoints would need frames after the
  end), so a stored episode always stops before the route ended: the data is cut off, not at a
  terminal state. The route's outcome is in the dataset's ``info.json``;
* ``infos``: every other recorded feature (the labels: waypoints, segmentations, light and stop
  states, the expert's control and hazards, the pose, ...) for each of the ``n`` frames.

The env spec stored with it (``PCSGUrban-v0`` with the dataset's sensor preset and suite) lets
``MinariDataset.recover_environment()`` rebuild the env, whose observation space the dataset's
equals (``command`` is the env's ``Discrete(6)``, stored as int64; the pcsg-bench dataset keeps
it as int8).

Only datasets recorded with rewards (format version 3, ``info.json`` ``rewards``) can be exported;
nothing is invented for older ones. Minari writes under ``MINARI_DATASETS_PATH`` (default
``~/.minari/datasets``); images are stored losslessly (no JPEG encoding).
"""

from __future__ import annotations

import os
import shutil
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from pcsg_bench.dataset.index import features_from_info, load_dataset_info
from pcsg_bench.dataset.schema import REWARD_FEATURES, FeatureSpec
from pcsg_bench.dataset.storage import DatasetError, read_episode, resolve_episode_file

if TYPE_CHECKING:
    from minari.data_collector import EpisodeBuffer

__all__ = [
    "MINARI_INSTALL",
    "OBSERVATION_FEATURES",
    "MinariExport",
    "action_space",
    "export_minari",
    "observation_space",
]

#: The dataset features that form the Minari observation (the env's observation keys).
OBSERVATION_FEATURES: tuple[str, ...] = (
    "rgb",
    "lidar_bev",
    "measurements",
    "target_point",
    "command",
)
#: The observation feature the env gives as a ``Discrete`` (the dataset stores it as int8).
CLASS_OBSERVATION = "command"
#: How to get the optional dependency (one line, shown when it is missing).
MINARI_INSTALL = 'Minari export needs the minari package: pip install "pcsg-bench[minari]"'
ACTION_FEATURE, REWARD_FEATURE = REWARD_FEATURES
#: Minari's reminders about optional metadata (author, e-mail, code link, evaluation env).
MINARI_METADATA_WARNINGS = (r"`(code_permalink|author|author_email|eval_env)` is set to None",)


@dataclass(frozen=True)
class MinariExport:
    """What :func:`export_minari` wrote.

    Attributes:
        dataset_id: The Minari dataset id (``namespace/name-vN``).
        path: The Minari dataset's folder.
        episodes: Episodes exported.
        steps: Transitions exported (frames minus one per episode).
        skipped: Episodes left out because they hold fewer than two frames (no transition).
    """

    dataset_id: str
    path: Path
    episodes: int
    steps: int
    skipped: int


def _import_minari() -> Any:
    try:
        import minari
    except ImportError as exc:
        raise ImportError(MINARI_INSTALL) from exc
    return minari


def feature_space(spec: FeatureSpec) -> spaces.Box:
    """A ``Box`` holding every value a feature may store (its bounds, classes or dtype range)."""
    dtype = spec.np_dtype
    if spec.classes is not None:
        low, high = 0, len(spec.classes) - 1
    elif dtype.kind in "iu":
        info = np.iinfo(dtype)
        low, high = info.min, info.max
    else:
        low, high = -np.inf, np.inf
    if spec.low is not None:
        low = spec.low
    if spec.high is not None:
        high = spec.high
    return spaces.Box(
        low=np.broadcast_to(np.asarray(low, dtype=dtype), spec.shape).copy(),
        high=np.broadcast_to(np.asarray(high, dtype=dtype), spec.shape).copy(),
        shape=spec.shape,
        dtype=dtype,
    )


def observation_space(env_id: str, sensors: str) -> spaces.Dict:
    """The Minari observation space: the env's own (``env_id`` with ``sensors``), so that
    ``MinariDataset.observation_space`` equals the space of the env ``recover_environment()``
    rebuilds (``command`` a ``Discrete``, the measurements and target point with its bounds).
    """
    env = gym.make(env_id, sensors=sensors)
    try:
        space = env.observation_space
    finally:
        env.close()
    return spaces.Dict({name: space[name] for name in OBSERVATION_FEATURES})


def action_space(features: Mapping[str, FeatureSpec]) -> spaces.Box:
    """The Minari action space of a dataset schema (``[steer, throttle, brake]``)."""
    return feature_space(features[ACTION_FEATURE])


def _observation(name: str, values: np.ndarray) -> np.ndarray:
    """A feature's frames as the env observes them (a class feature as Discrete's int64)."""
    return values.astype(np.int64) if name == CLASS_OBSERVATION else values


def _episode_buffer(index: int, seed: int | None, frames: dict[str, np.ndarray]) -> EpisodeBuffer:
    """One recorded episode (``n >= 2`` frames) as a Minari episode of ``n - 1`` transitions."""
    from minari.data_collector import EpisodeBuffer

    steps = len(frames[REWARD_FEATURE]) - 1
    truncations = np.zeros(steps, dtype=bool)
    truncations[-1] = True  # the recording stops before the route's end (module docstring)
    skip = (*OBSERVATION_FEATURES, *REWARD_FEATURES)
    return EpisodeBuffer(
        id=index,
        seed=seed,
        observations={name: _observation(name, frames[name]) for name in OBSERVATION_FEATURES},
        actions=frames[ACTION_FEATURE][:steps],
        rewards=frames[REWARD_FEATURE][:steps].astype(np.float64).tolist(),
        terminations=np.zeros(steps, dtype=bool).tolist(),
        truncations=truncations.tolist(),
        infos={name: arr for name, arr in frames.items() if name not in skip},
    )


def _checked_source(root: Path) -> tuple[dict, dict[str, FeatureSpec]]:
    """The dataset's index and schema; refuse a dataset recorded without rewards."""
    info = load_dataset_info(root)
    features = features_from_info(info)
    if not info.get("rewards") or not set(REWARD_FEATURES) <= set(features):
        raise DatasetError(
            f"dataset {root} was recorded without rewards (format version "
            f"{info['format_version']}): re-collect it with this version of pcsg-bench "
            f"(`pcsg-bench collect`) to export it for offline RL"
        )
    return info, features


def _target(minari: Any, dataset_id: str) -> Path:
    """The Minari folder of ``dataset_id``; refuse a malformed or existing id."""
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    # Minari joins a relative MINARI_DATASETS_PATH to paths it already joined (a doubled
    # path); resolved once here against the working directory, it means what the user wrote.
    home = os.environ.get("MINARI_DATASETS_PATH")
    if home and not os.path.isabs(home):
        os.environ["MINARI_DATASETS_PATH"] = os.path.abspath(home)

    try:
        parse_dataset_id(dataset_id)
    except ValueError as exc:
        raise ValueError(
            f"bad Minari dataset id {dataset_id!r}: use namespace/name-vN, e.g. "
            f"pcsg/training-small-v0"
        ) from exc
    path = Path(get_dataset_path(dataset_id))
    if path.exists():
        raise FileExistsError(
            f"Minari dataset {dataset_id} already exists in {path.parent}; choose another name "
            f"or version (-vN)"
        )
    return path


def export_minari(
    root: str | os.PathLike, dataset_id: str, *, description: str | None = None
) -> MinariExport:
    """Write a pcsg-bench dataset as the Minari dataset ``dataset_id`` (see the module docs).

    Episodes are read and written one at a time, so memory holds one episode. If anything fails,
    the half-written Minari dataset is removed (the source is only read).

    Args:
        root: The pcsg-bench dataset directory.
        dataset_id: Minari id ``namespace/name-vN`` (e.g. ``pcsg/training-small-v0``), created
            under ``MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``).
        description: The Minari dataset's description (default: names the source and the
            mapping).

    Returns:
        What was written.

    Raises:
        ImportError: minari is not installed (the message says how to install it).
        DatasetError: The dataset was recorded without rewards, or a file of it is broken.
        ValueError: A malformed ``dataset_id``, or a dataset without an episode of two frames.
        FileExistsError: A Minari dataset ``dataset_id`` exists already.
    """
    minari = _import_minari()
    root = Path(root)
    info, features = _checked_source(root)
    path = _target(minari, dataset_id)
    entries = [e for e in info["episodes"] if int(e["n_frames"]) >= 2]
    if not entries:
        raise ValueError(f"dataset {root} has no episode of two frames or more to export")
    description = description or (
        f"pcsg-bench dataset {root.name} ({info['env_id']}, sensors "
        f"{info['sensor_preset']['name']}, {info['fps']} Hz transitions, expert "
        f"{info['expert_version']}); rewards are the env's, summed between recorded frames"
    )
    try:
        with warnings.catch_warnings():
            for message in MINARI_METADATA_WARNINGS:  # optional metadata we have no value for
                warnings.filterwarnings("ignore", message=message, category=UserWarning)
            steps = _write(minari, root, dataset_id, info, entries, features, description)
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        raise
    skipped = len(info["episodes"]) - len(entries)
    return MinariExport(dataset_id, path, len(entries), steps, skipped)


def _env_spec(info: dict) -> EnvSpec:
    """The env the data came from, so ``MinariDataset.recover_environment()`` rebuilds it."""
    spec = gym.spec(info["env_id"])
    suite = info.get("config", {}).get("suite")
    kwargs = {"sensors": info["sensor_preset"]["name"], **({"suite": suite} if suite else {})}
    return replace(spec, kwargs={**spec.kwargs, **kwargs})


def _write(
    minari: Any,
    root: Path,
    dataset_id: str,
    info: dict,
    entries: list[dict],
    features: Mapping[str, FeatureSpec],
    description: str,
) -> int:
    """Create the Minari dataset from the first episode and append the others one by one."""
    env_spec = _env_spec(info)
    steps = 0
    dataset = None
    for index, entry in enumerate(entries):
        frames = read_episode(resolve_episode_file(root, entry))
        buffer = _episode_buffer(index, entry.get("seed"), frames)
        steps += len(buffer)
        if dataset is None:
            dataset = minari.create_dataset_from_buffers(
                dataset_id,
                [buffer],
                env=env_spec,
                observation_space=observation_space(info["env_id"], info["sensor_preset"]["name"]),
                action_space=action_space(features),
                algorithm_name="pcsg-bench expert",
                description=description,
                data_format="hdf5",
                jpeg_encoding=False,  # exact images: observations round-trip bit for bit
            )
        else:
            dataset.update_dataset_from_buffer([buffer])
    return steps
