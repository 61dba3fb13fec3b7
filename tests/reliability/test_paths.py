"""Names and paths read from file content never lead outside their folder."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pcsg_bench.cli import main
from pcsg_bench.core.file_names import MAX_SLUG_CHARS, safe_file_name
from pcsg_bench.dataset import DatasetError, DrivingDataset, verify_dataset
from pcsg_bench.dataset.storage import resolve_episode_file
from pcsg_bench.leaderboard.report import route_map_path
from pcsg_bench.leaderboard.results import load_results

# -- file names from results files -------------------------------------------------------------


@pytest.mark.parametrize("name", ["pcsg", "expert", "late_fusion-v2", "town01-like_0003", "a.b"])
def test_safe_names_are_kept(name: str) -> None:
    assert safe_file_name(name) == name


@pytest.mark.parametrize(
    ("name", "slug"),
    [
        ("../../x", "x-"),
        ("module:Class", "module-Class-"),
        ("my.pkg:Agent", "my.pkg-Agent-"),
        ("/etc/passwd", "etc-passwd-"),
        ("..", ""),
        (".hidden", "hidden-"),
        ("-rf", "rf-"),
        ("a b\\c\x00", "a-b-c-"),
        ("", ""),
        ("ü", ""),
    ],
)
def test_unsafe_names_become_a_slug_and_a_hash(name: str, slug: str) -> None:
    safe = safe_file_name(name)
    assert safe.startswith(slug) and len(safe) == len(slug) + 8
    assert safe not in (".", "..") and not set(safe) & set("/\\:\x00 ")


def test_sanitised_names_stay_unique_and_short() -> None:
    names = ["a:b", "a/b", "a b", "a-b", "a:b:"]
    assert len({safe_file_name(n) for n in names}) == len(names)
    assert len(safe_file_name("x" * 1000)) <= MAX_SLUG_CHARS + 9


class _Record:
    def __init__(self, agent: str, route_id: str, seed: int = 0) -> None:
        self.agent, self.route_id, self.seed = agent, route_id, seed


@pytest.mark.parametrize(
    "agent", ["../../x", "/tmp/abs", "module:Class", "..", "a/../../b", "C:\\x"]
)
def test_route_maps_stay_in_the_maps_folder(agent: str, tmp_path: Path) -> None:
    out = tmp_path / "report"
    path = route_map_path(out, _Record(agent, "../../smoke/signal-left", 3))
    assert path.parent == out / "maps" and ":" not in path.name
    assert path.resolve().parent == (out / "maps").resolve()


def test_ordinary_route_map_names_are_unchanged(tmp_path: Path) -> None:
    path = route_map_path(tmp_path, _Record("pcsg", "town05-short-like/0003", 1))
    assert path == tmp_path / "maps" / "pcsg_town05-short-like_0003_seed1.png"


# -- results files -----------------------------------------------------------------------------


@pytest.mark.parametrize("content", [bytes(range(256)), b"\x89PNG\r\n\x1a\n\x00\x00", b"{" * 10**5])
def test_binary_or_garbage_results_name_the_file(content: bytes, tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    path.write_bytes(content)
    with pytest.raises(ValueError) as info:
        load_results(tmp_path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


# -- dataset episode files -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two one-episode datasets side by side (collected once for this module)."""
    base = tmp_path_factory.mktemp("paths")
    for name in ("ds", "other"):
        args = ["collect", "--suite", "smoke", "--episodes", "1", "--sensors", "small"]
        assert main([*args, "--out", str(base / name), "--quiet"]) == 0
    return base


@pytest.fixture
def dataset(collected: Path, tmp_path: Path) -> Path:
    shutil.copytree(collected, tmp_path, dirs_exist_ok=True)
    return tmp_path / "ds"


def _set_file(root: Path, value: object) -> str:
    info_path = root / "info.json"
    info = json.loads(info_path.read_text())
    info["episodes"][0]["file"] = value
    info_path.write_text(json.dumps(info))
    return info["episodes"][0]["id"]


def _escapes(root: Path) -> list[object]:
    other = next((root.parent / "other" / "episodes").glob("*.npz"))
    return [
        str(other),  # absolute: another dataset's episode
        f"../other/episodes/{other.name}",
        f"episodes/../../other/episodes/{other.name}",
        "/etc/passwd",
        "",
        None,
        "episodes\\..\\..\\x.npz",
    ]


def test_good_entries_resolve_inside(dataset: Path) -> None:
    info = json.loads((dataset / "info.json").read_text())
    entry = info["episodes"][0]
    assert resolve_episode_file(dataset, entry) == dataset / entry["file"]


@pytest.mark.parametrize("index", range(7))
def test_escaping_episode_entries_are_refused(dataset: Path, index: int) -> None:
    value = _escapes(dataset)[index]
    eid = _set_file(dataset, value)
    with pytest.raises(DatasetError) as info:
        DrivingDataset(dataset)  # refused before any worker reads a frame
    message = str(info.value)
    assert str(dataset / "info.json") in message and repr(eid) in message and repr(value) in message
    report = verify_dataset(dataset)
    assert report.problems[0].path == dataset / "info.json" and repr(eid) in str(report.problems[0])
    assert "not listed in info.json" in str(report.problems[1])  # the file it should have named


def test_symlink_escape_is_refused(dataset: Path) -> None:
    other = next((dataset.parent / "other" / "episodes").glob("*.npz"))
    link = dataset / "episodes" / "link.npz"
    link.symlink_to(other)
    eid = _set_file(dataset, "episodes/link.npz")
    with pytest.raises(DatasetError, match="outside the dataset") as info:
        DrivingDataset(dataset)
    assert repr(eid) in str(info.value)


def test_symlink_inside_the_dataset_is_fine(dataset: Path) -> None:
    episode = next((dataset / "episodes").glob("*.npz"))
    link = dataset / "episodes" / "link.npz"
    link.symlink_to(episode.name)
    _set_file(dataset, "episodes/link.npz")
    assert len(DrivingDataset(dataset)) > 0
