"""Resuming a collection may extend it, never shrink it silently; train resumes from epoch 1."""

from pathlib import Path

import pytest

from pcsg_bench.expert.recorder import CollectConfig, collect


def _cfg(out: Path, **kw) -> CollectConfig:
    return CollectConfig(out=str(out), suite="smoke", sensors="small", resume=True, **kw)


def test_a_collection_extends_but_never_shrinks(tmp_path):
    out = tmp_path / "ds"
    collect(_cfg(out, episodes=1), progress=False)
    info = collect(_cfg(out, episodes=2), progress=False)  # extended: one more episode
    ids = [e["id"] for e in info["episodes"]]
    assert len(ids) == 2
    files = {p.name: p.read_bytes() for p in (out / "episodes").iterdir()}
    for smaller in ({"episodes": 1}, {"frames": 1}):
        with pytest.raises(ValueError) as err:
            collect(_cfg(out, **smaller), progress=False)
        message = str(err.value)
        assert "cannot resume" in message and "already holds 2 episodes" in message
        assert "\n" not in message
    assert {p.name: p.read_bytes() for p in (out / "episodes").iterdir()} == files
