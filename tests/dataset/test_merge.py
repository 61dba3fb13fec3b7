"""``dataset merge``: one dataset from several, by hard links, schemas and ids checked."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pcsg_bench.cli import main
from pcsg_bench.dataset import DatasetError, load_dataset_info, read_episode
from pcsg_bench.dataset.merge import merge_datasets
from pcsg_bench.expert.recorder import CollectConfig, collect


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("sources")
    out = []
    for seed in (0, 1):
        d = root / f"s{seed}"
        collect(
            CollectConfig(out=str(d), suite="smoke", episodes=1, sensors="small", seed=seed),
            progress=False,
        )
        out.append(d)
    return out


def test_the_merge_holds_every_episode_unchanged(sources: list[Path], tmp_path: Path) -> None:
    info = merge_datasets(sources, tmp_path / "m")
    parts = [load_dataset_info(s) for s in sources]
    assert info["totals"]["frames"] == sum(p["totals"]["frames"] for p in parts)
    assert sorted(e["id"] for e in info["episodes"]) == sorted(
        e["id"] for p in parts for e in p["episodes"]
    )
    for p, src in zip(parts, sources, strict=True):
        for e in p["episodes"]:
            a, b = read_episode(src / e["file"]), read_episode(tmp_path / "m" / e["file"])
            for k in a:  # the same file: NaN stop lines included
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    collection = json.loads((tmp_path / "m" / "collection.json").read_text())
    assert [m["path"] for m in collection["config"]["merged"]] == [str(s) for s in sources]
    assert main(["dataset", "verify", str(tmp_path / "m")]) == 0


def test_a_merge_refuses_shared_ids_other_schemas_and_a_used_output(
    sources: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    twin = tmp_path / "twin"  # the same episode ids as sources[0]
    shutil.copytree(sources[0], twin)
    with pytest.raises(DatasetError, match="another --seed"):
        merge_datasets([sources[0], twin], tmp_path / "m1")
    other = tmp_path / "other"  # recorded by another expert
    shutil.copytree(sources[1], other)
    collection = json.loads((other / "collection.json").read_text())
    (other / "collection.json").write_text(json.dumps({**collection, "expert_version": "0"}))
    with pytest.raises(DatasetError, match="expert_version"):
        merge_datasets([sources[0], other], tmp_path / "m2")
    with pytest.raises(ValueError, match="two or more"):
        merge_datasets([sources[0]], tmp_path / "m3")
    assert main(["dataset", "merge", str(sources[0]), str(sources[1]), "--out", str(twin)]) == 2
    assert "not empty" in capsys.readouterr().err
