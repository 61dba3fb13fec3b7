"""``pcsg-bench dagger``: one iteration end to end on a smoke route, then a resume."""

from __future__ import annotations

import json
from pathlib import Path

from pcsg_bench.agents.checkpoint import read_checkpoint_config
from pcsg_bench.agents.pretrained import pretrained_checkpoint
from pcsg_bench.cli import main
from pcsg_bench.dataset import load_dataset_info


def test_one_dagger_iteration_collects_merges_trains_and_resumes(tmp_path: Path, capsys) -> None:
    data, out = tmp_path / "expert", tmp_path / "dagger"
    init = pretrained_checkpoint("pcsg-small")  # its own model options are kept (measurements)
    collect = ["collect", "--suite", "smoke", "--episodes", "1", "--sensors", "small"]
    assert main([*collect, "--out", str(data), "--quiet"]) == 0
    # β = 1: the expert drives (so the route ends quickly) and labels every state by forking.
    dagger = ["dagger", "--data", str(data), "--init", str(init), "--suite", "smoke"]
    dagger += ["--iterations", "1", "--episodes", "1", "--beta", "1", "--epochs", "1"]
    dagger += ["--batch-size", "8", "--val-towns", "--out", str(out), "--quiet"]
    assert main(dagger) == 0
    state = json.loads((out / "dagger.json").read_text())
    it = state["iterations"]["1"]
    assert it["policy"] == str(init) and it["beta"] == 1.0
    merged = load_dataset_info(out / "iter-1" / "merged")
    assert merged["totals"]["episodes"] == 2
    assert (
        merged["totals"]["frames"]
        == it["on_policy_frames"] + load_dataset_info(data)["totals"]["frames"]
    )
    assert next(e for e in merged["episodes"] if "policy" in e)["policy"]["beta"] == 1.0
    best = out / "iter-1" / "run" / "best"
    assert read_checkpoint_config(best)[1] == read_checkpoint_config(init)[1]  # the same model
    capsys.readouterr()
    assert main([*dagger, "--resume"]) == 0  # finished: nothing is redone
    assert str(out / "iter-1" / "run" / "best") in capsys.readouterr().out
    assert main(dagger) == 2  # the folder holds a run: --resume or another --out
