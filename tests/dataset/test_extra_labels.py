"""The optional extra labels in the dataset format: schema, NaN rows, writer, index, stats, Dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from pcsg_bench.dataset import (
    DatasetWriter,
    DrivingDataset,
    FeatureSpec,
    dataset_features,
    dataset_info,
    load_dataset_info,
    load_dataset_stats,
    rebuild_info,
    validate_frames,
    verify_dataset,
)
from pcsg_bench.dataset.index import features_from_info
from pcsg_bench.dataset.schema import EXTRA_LABELS
from pcsg_bench.dataset.storage import FORMAT_VERSION
from pcsg_bench.envs.sensors.objects import BOX_COMPONENTS, DENSITY_CHANNELS
from tests.dataset.test_dataset import make_frames, make_meta

EXTRA = dataset_features("small", extra_labels=True)


def extra_frames(n: int, seed: int) -> dict[str, np.ndarray]:
    """A schema-valid episode with the extra labels."""
    rng = np.random.default_rng(seed)
    f = make_frames(n, seed)
    f["depth"] = np.full((n, 96, 128), 150.0, np.float16)
    f["depth"][:, 48:] = rng.uniform(1.0, 150.0, (n, 48, 128)).astype(np.float16)
    boxes = np.full((n, 32, 7), np.nan, np.float32)
    for i in range(n):  # frame i holds i objects
        boxes[i, :i] = rng.normal(size=(i, 7)).astype(np.float32)
    f["boxes"] = boxes
    f["density_map"] = np.zeros((n, 20, 20, 7), np.float32)
    f["density_map"][:, 5, 9] = [1.0, -0.5, -0.5, 0.0, 4.6, 1.9, 3.0]
    f["is_junction"] = (np.arange(n) % 2).astype(np.uint8)
    return f


def test_schema_of_the_extra_labels_follows_the_contract():
    base = dataset_features("small")
    assert not set(EXTRA_LABELS) & set(base)
    assert list(EXTRA) == [*base, *EXTRA_LABELS]  # the old features unchanged, the extra last
    assert all(EXTRA[n] == base[n] for n in base)
    for preset, (h, w) in (("small", (96, 128)), ("paper", (300, 400))):
        f = dataset_features(preset, extra_labels=True)
        got = {n: (f[n].dtype, f[n].shape) for n in EXTRA_LABELS}
        assert got == {
            "depth": ("float16", (h, w)),
            "boxes": ("float32", (32, 7)),
            "density_map": ("float32", (20, 20, 7)),
            "is_junction": ("uint8", ()),
        }
    assert (
        EXTRA["boxes"].components
        == BOX_COMPONENTS
        == (
            "x",
            "y",
            "length",
            "width",
            "yaw",
            "speed",
            "class",
        )
    )
    assert EXTRA["density_map"].components == DENSITY_CHANNELS
    assert EXTRA["is_junction"].classes == ("no", "yes")
    assert EXTRA["boxes"].nan_rows and not EXTRA["boxes"].nan_allowed
    assert EXTRA["depth"].low == 0.0 and EXTRA["depth"].high == 150.0


def test_nan_rows_validation():
    spec = {"boxes": EXTRA["boxes"]}
    ok = np.full((3, 32, 7), np.nan, np.float32)  # frame 0: no objects
    ok[1, :2] = 1.0
    ok[2] = 2.0  # all 32 rows present
    assert validate_frames({"boxes": ok}, spec) == 3
    partial = ok.copy()
    partial[1, 1, 3] = np.nan
    with pytest.raises(ValueError, match="row 1 of frame 1 mixes NaN"):
        validate_frames({"boxes": partial}, spec)
    gap = ok.copy()
    gap[1, 5] = 1.0  # a present row after absent ones
    with pytest.raises(ValueError, match="frame 1 has a present row 5 after an absent"):
        validate_frames({"boxes": gap}, spec)
    inf = ok.copy()
    inf[2, 0, 0] = np.inf
    with pytest.raises(ValueError, match="row 0 of frame 2 mixes NaN/inf"):
        validate_frames({"boxes": inf}, spec)
    # Bounds apply to the present rows only, and name the right frame.
    bounded = {"b": FeatureSpec("float32", (4, 2), nan_rows=True, low=0.0, high=5.0)}
    arr = np.full((2, 4, 2), np.nan, np.float32)
    arr[0, 0] = 1.0
    arr[1, :3] = 2.0
    assert validate_frames({"b": arr}, bounded) == 2
    arr[1, 2, 1] = 6.0
    with pytest.raises(ValueError, match=r"above its high bound 5\.0 in frame 1"):
        validate_frames({"b": arr}, bounded)
    # nan_rows needs a float dtype with rows, and excludes nan_allowed.
    with pytest.raises(ValueError, match="nan_rows only applies"):
        FeatureSpec("uint8", (4, 2), nan_rows=True)
    with pytest.raises(ValueError, match="nan_rows only applies"):
        FeatureSpec("float32", (4,), nan_rows=True)
    with pytest.raises(ValueError, match="exclusive"):
        FeatureSpec("float32", (4, 2), nan_rows=True, nan_allowed=True)


def test_feature_specs_round_trip_through_json():
    stored = json.loads(json.dumps({"features": {n: s.to_dict() for n, s in EXTRA.items()}}))
    back = features_from_info(stored)
    assert {n: s.to_dict() for n, s in back.items()} == stored["features"]
    assert back["boxes"].nan_rows and stored["features"]["boxes"]["nan_rows"] is True


def write_extra_dataset(root: Path) -> Path:
    with DatasetWriter(
        root, env_id="PCSGUrban-v0", sensor_preset="small", expert_version="t", extra_labels=True
    ) as w:
        w.write_episode("a", extra_frames(3, 1), make_meta("town01", "r0", 1))
        w.write_episode("b", extra_frames(4, 2), make_meta("town02", "r1", 2))
        w.finalize()
    return root


def test_writer_index_stats_verify_and_dataset_with_extra_labels(tmp_path):
    root = write_extra_dataset(tmp_path / "ds")
    info = load_dataset_info(root)
    assert info["format_version"] == FORMAT_VERSION == 3
    assert info["extra_labels"] is True
    assert set(EXTRA_LABELS) <= set(info["features"])
    assert info["features"]["boxes"]["nan_rows"] is True
    assert json.loads((root / "collection.json").read_text())["extra_labels"] is True
    report = verify_dataset(root)
    assert report.ok, report.problems
    stats = load_dataset_stats(root)
    assert len(stats["moments"]["depth"]["mean"]) == 96  # per image row
    assert stats["moments"]["density_map"]["components"] == list(DENSITY_CHANNELS)
    assert stats["moments"]["density_map"]["max"][0] == 1.0
    assert stats["histograms"]["is_junction"]["counts"] == [4, 3]
    text = dataset_info(root)
    assert "extra labels recorded (depth, boxes, density_map, is_junction)" in text
    assert "float16" in text and "(32, 7)" in text
    # A rebuilt index is the same as the finalized one.
    before = (root / "info.json").read_bytes(), (root / "stats.json").read_bytes()
    rebuild_info(root)
    assert before == ((root / "info.json").read_bytes(), (root / "stats.json").read_bytes())
    # The Dataset returns them as tensors of the stored dtypes and shapes.
    ds = DrivingDataset(root)
    item = ds[ds.episode_frames("b")[2]]
    assert item["depth"].dtype == torch.float16 and item["depth"].shape == (96, 128)
    assert item["boxes"].dtype == torch.float32 and item["boxes"].shape == (32, 7)
    assert torch.isfinite(item["boxes"][:2]).all() and torch.isnan(item["boxes"][2:]).all()
    assert item["density_map"].shape == (20, 20, 7)
    assert item["is_junction"].dtype == torch.uint8 and item["is_junction"].shape == ()
    assert int(item["is_junction"]) == 0
    only = DrivingDataset(root, features=["rgb", "boxes"])
    assert set(only[0]) == {"rgb", "boxes"}


def test_writer_refuses_mixing_with_and_without_extra_labels(tmp_path):
    root = write_extra_dataset(tmp_path / "ds")
    with pytest.raises(ValueError, match="extra_labels"):
        DatasetWriter(root, env_id="PCSGUrban-v0", sensor_preset="small", expert_version="t")
    reopened = DatasetWriter.open(root)
    assert reopened.extra_labels and "depth" in reopened.features
    with pytest.raises(ValueError, match=r"miss feature\(s\) \[.boxes"):
        reopened.write_episode("c", make_frames(2, 3), make_meta())
    reopened.close()


def test_verify_finds_an_extra_feature_of_the_wrong_shape(tmp_path):
    root = write_extra_dataset(tmp_path / "ds")
    info = json.loads((root / "info.json").read_text())
    info["features"]["boxes"]["shape"] = [16, 7]
    coll = json.loads((root / "collection.json").read_text())
    coll["features"]["boxes"]["shape"] = [16, 7]
    for name, doc in (("info.json", info), ("collection.json", coll)):
        (root / name).write_text(json.dumps(doc))
    report = verify_dataset(root)
    assert not report.ok
    assert any("'boxes'" in str(p) and "(3, 16, 7)" in str(p) for p in report.problems)
