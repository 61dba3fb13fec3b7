"""Minari export: a collected dataset reads back exactly with ``minari.load_dataset``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from pcsg_bench.dataset import DatasetError, DatasetWriter, load_dataset_info, read_episode
from pcsg_bench.dataset.minari_export import (
    OBSERVATION_FEATURES,
    action_space,
    export_minari,
    observation_space,
)
from pcsg_bench.dataset.schema import REWARD_FEATURES, dataset_features
from pcsg_bench.expert.recorder import CollectConfig, collect

minari = pytest.importorskip("minari")

DATASET_ID = "pcsg/smoke-small-v0"


@pytest.fixture(scope="module")
def collected(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("collect") / "ds"
    collect(
        CollectConfig(out=str(root), suite="smoke", episodes=2, sensors="small"), progress=False
    )
    return root


@pytest.fixture
def minari_home(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def test_load_dataset_reads_back_the_observations_actions_rewards_and_flags(collected, minari_home):
    done = export_minari(collected, DATASET_ID)
    assert done.path == minari_home / DATASET_ID and done.episodes == 2 and done.skipped == 0
    info = load_dataset_info(collected)
    ds = minari.load_dataset(DATASET_ID)
    assert ds.total_episodes == 2 and ds.total_steps == done.steps == info["totals"]["frames"] - 2
    features = dataset_features("small", rewards=True)
    assert ds.observation_space == observation_space("PCSGUrban-v0", "small")
    assert ds.action_space == action_space(features)
    for entry, episode in zip(info["episodes"], ds.iterate_episodes(), strict=True):
        frames = read_episode(collected / entry["file"])
        n = len(frames["reward"])
        for name in OBSERVATION_FEATURES:
            assert episode.observations[name].dtype == ds.observation_space[name].dtype, name
            np.testing.assert_array_equal(episode.observations[name], frames[name], err_msg=name)
        np.testing.assert_array_equal(episode.actions, frames["action"][:-1])
        np.testing.assert_array_equal(episode.rewards, frames["reward"][:-1].astype(np.float64))
        assert not episode.terminations.any()
        assert episode.truncations.tolist() == [False] * (n - 2) + [True]
        np.testing.assert_array_equal(episode.infos["waypoints"], frames["waypoints"])
        np.testing.assert_array_equal(episode.infos["stop_line"], frames["stop_line"])  # NaNs too
        assert set(episode.infos) == set(frames) - set(OBSERVATION_FEATURES) - set(REWARD_FEATURES)
    assert sum(float(e.rewards.sum()) for e in ds.iterate_episodes()) > 0  # the expert progressed
    env = ds.recover_environment()
    assert env.observation_space == ds.observation_space  # the env's own space, command included
    for episode in ds.iterate_episodes():
        assert all(env.observation_space.contains(o) for o in _frames(episode.observations))
    env.close()


def _frames(observations: dict) -> list[dict]:
    n = len(observations["command"])
    return [{k: v[i] for k, v in observations.items()} for i in range(0, n, max(1, n // 5))]


def test_an_existing_or_malformed_id_is_refused_and_nothing_is_overwritten(collected, minari_home):
    export_minari(collected, DATASET_ID)
    before = sorted(p.name for p in (minari_home / DATASET_ID).rglob("*"))
    with pytest.raises(FileExistsError, match="already exists"):
        export_minari(collected, DATASET_ID)
    assert sorted(p.name for p in (minari_home / DATASET_ID).rglob("*")) == before
    with pytest.raises(ValueError, match="use namespace/name-vN"):
        export_minari(collected, "pcsg/no version")


def test_a_dataset_recorded_without_rewards_says_to_re_collect(tmp_path, minari_home):
    root = tmp_path / "old"
    writer = DatasetWriter(root, env_id="PCSGUrban-v0", sensor_preset="small", expert_version="x")
    writer.finalize()
    writer.close()
    with pytest.raises(DatasetError, match=r"recorded without rewards.*re-collect it"):
        export_minari(root, DATASET_ID)
    assert not (minari_home / DATASET_ID).exists()


def test_the_v1_fixture_is_refused_in_one_line(tmp_path, minari_home):
    root = tmp_path / "v1"
    shutil.copytree(Path(__file__).parent / "data" / "format_v1", root)
    with pytest.raises(DatasetError, match=r"format version 1\): re-collect"):
        export_minari(root, DATASET_ID)


def test_a_relative_minari_datasets_path_is_the_working_directorys(
    collected, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MINARI_DATASETS_PATH", "minari-rel")  # as the --help example gives it
    done = export_minari(collected, "pcsg/relative-small-v0")
    assert done.path == tmp_path / "minari-rel" / "pcsg" / "relative-small-v0"
    assert minari.load_dataset("pcsg/relative-small-v0").total_episodes == 2
