"""``dataset verify``: every broken dataset file is named; a DataLoader worker's error is one line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from pcsg_bench.cli import main
from pcsg_bench.dataset import DatasetError, DrivingDataset, verify_dataset
from pcsg_bench.dataset.storage import read_episode, read_episode_record, write_episode_npz


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real one-episode dataset (collected once for this module)."""
    root = tmp_path_factory.mktemp("verify") / "ds"
    args = ["collect", "--suite", "smoke", "--episodes", "1", "--sensors", "small"]
    assert main([*args, "--out", str(root), "--quiet"]) == 0
    return root


@pytest.fixture
def dataset(collected: Path, tmp_path: Path) -> Path:
    """A fresh copy of the collected dataset, free to break."""
    return Path(shutil.copytree(collected, tmp_path / "ds"))


def _episode(root: Path) -> Path:
    return next((root / "episodes").glob("*.npz"))


def _verify_cli(root: Path, capsys: pytest.CaptureFixture, *cmd: str) -> tuple[int, str, str]:
    rc = main([*(cmd or ("dataset", "verify")), str(root)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_good_dataset_verifies_clean(dataset: Path, capsys: pytest.CaptureFixture) -> None:
    report = verify_dataset(dataset)
    assert report.ok and report.episodes == 1
    rc, out, err = _verify_cli(dataset, capsys)
    assert rc == 0 and "OK (1 episode file(s) checked)" in out and not err


def _truncate(root: Path) -> Path:
    path = _episode(root)
    path.write_bytes(path.read_bytes()[:5000])
    return path


def _garbage_collection(root: Path) -> Path:
    path = root / "collection.json"
    path.write_bytes(b"\x00\xffnot json")
    return path


def _remove_stats(root: Path) -> Path:
    path = root / "stats.json"
    path.unlink()
    return path


def _wrong_shape(root: Path) -> Path:
    path = _episode(root)
    arrays = read_episode(path)
    arrays["control"] = arrays["control"][:, :2].copy()  # (n, 3) -> (n, 2)
    record = read_episode_record(path)
    with open(path, "wb") as fh:
        write_episode_npz(fh, arrays, record)
    return path


def _other_settings(root: Path) -> Path:
    path = root / "collection.json"
    doc = json.loads(path.read_text())
    doc["fps"] = 10.0
    path.write_text(json.dumps(doc))
    return path


def _stale_stats(root: Path) -> Path:
    path = root / "stats.json"
    doc = json.loads(path.read_text())
    doc["frames"] += 1
    path.write_text(json.dumps(doc))
    return path


def _unindexed_episode(root: Path) -> Path:
    path = root / "episodes" / "e999999-extra.npz"
    shutil.copy(_episode(root), path)
    return path


def _missing_member(root: Path) -> Path:
    path = _episode(root)
    arrays = read_episode(path)
    del arrays["lidar_bev"]
    record = read_episode_record(path)
    with open(path, "wb") as fh:
        write_episode_npz(fh, arrays, record)
    return path


@pytest.mark.parametrize(
    ("breaker", "problem"),
    [
        (_truncate, "corrupt episode file"),
        (_garbage_collection, "dataset collection file"),
        (_remove_stats, "not found"),
        (_wrong_shape, "feature 'control' is float32(97, 2), the schema says float32(97, 3)"),
        (_other_settings, "settings ['fps'] differ"),
        (_stale_stats, "do not match info.json's totals"),
        (_unindexed_episode, "not listed in info.json"),
        (_missing_member, "lacks feature(s) ['lidar_bev']"),
    ],
)
def test_each_broken_file_is_named(
    dataset: Path, capsys: pytest.CaptureFixture, breaker, problem: str
) -> None:
    broken = breaker(dataset)
    report = verify_dataset(dataset)
    assert [p.path for p in report.problems] == [broken], report.problems
    assert problem in str(report.problems[0]) and str(broken) in str(report.problems[0])
    rc, out, err = _verify_cli(dataset, capsys)
    assert rc == 2
    assert out.splitlines() == [str(report.problems[0])]
    assert err.count("\n") == 1 and "1 broken file(s)" in err and "Traceback" not in err


def test_info_verify_checks_too(dataset: Path, capsys: pytest.CaptureFixture) -> None:
    broken = _truncate(dataset)
    rc, out, err = _verify_cli(dataset, capsys, "dataset", "info", "--verify")
    assert rc == 2 and "totals:" in out and str(broken) in out and "broken file(s)" in err
    assert main(["dataset", "info", str(dataset)]) == 0  # without --verify: index only


def test_several_problems_are_all_listed(dataset: Path) -> None:
    broken = {_truncate(dataset), _remove_stats(dataset), _garbage_collection(dataset)}
    report = verify_dataset(dataset)
    assert {p.path for p in report.problems} == broken
    assert "3 broken file(s)" in report.summary()


def test_not_a_dataset_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(FileNotFoundError, match="not a pcsg-bench dataset"):
        verify_dataset(tmp_path)
    assert main(["dataset", "verify", str(tmp_path / "nope")]) == 2
    assert "dataset directory not found" in capsys.readouterr().err


def test_dataloader_worker_error_is_one_line_naming_the_file(dataset: Path) -> None:
    broken = _truncate(dataset)
    loader = torch.utils.data.DataLoader(DrivingDataset(dataset), batch_size=4, num_workers=1)
    with pytest.raises(DatasetError) as info:
        next(iter(loader))
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message, message
    assert message.startswith(f"corrupt episode file {broken}")


def test_dataloader_worker_missing_file_is_one_line(dataset: Path) -> None:
    broken = _episode(dataset)
    ds = DrivingDataset(dataset)
    broken.unlink()
    loader = torch.utils.data.DataLoader(ds, batch_size=4, num_workers=1)
    with pytest.raises(DatasetError, match="is missing") as info:
        next(iter(loader))
    assert "\n" not in str(info.value) and str(broken) in str(info.value)
