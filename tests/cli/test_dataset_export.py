"""``pcsg-bench dataset export``: a collected dataset to Minari, and the one-line errors."""

import sys

import pytest

from pcsg_bench.cli import main
from pcsg_bench.expert.recorder import CollectConfig, collect


def test_export_writes_a_minari_dataset_that_loads(tmp_path, monkeypatch, capsys):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    data = tmp_path / "ds"
    collect(
        CollectConfig(out=str(data), suite="smoke", episodes=1, sensors="small"), progress=False
    )
    argv = ["dataset", "export", str(data), "--format", "minari", "--out", "pcsg/smoke-v0"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "wrote Minari dataset pcsg/smoke-v0 (1 episodes" in out
    assert minari.load_dataset("pcsg/smoke-v0").total_episodes == 1
    assert main(argv) == 2  # the id exists: refused, nothing overwritten
    assert "already exists" in capsys.readouterr().err


def test_export_without_minari_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "minari", None)  # import minari raises ImportError
    argv = ["dataset", "export", str(tmp_path), "--format", "minari", "--out", "pcsg/x-v0"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and 'pip install "pcsg-bench[minari]"' in err


def test_export_help_names_the_id_rule_and_examples(capsys):
    with pytest.raises(SystemExit):
        main(["dataset", "export", "--help"])
    out = capsys.readouterr().out
    assert "namespace/name-vN" in out and "MINARI_DATASETS_PATH" in out
    assert "--out pcsg/training-small-v0" in out
