"""``evaluate`` and ``leaderboard`` on the command line: labels, custom agents, mixed runs."""

from __future__ import annotations

import json
import sys

from pcsg_bench.cli import main

AGENT_SOURCE = '''
import numpy as np

from pcsg_bench.agents.base import Agent


class MyAgent(Agent):
    """Drives ahead for 20 steps, then gives up (a fast, deterministic route)."""

    name = "my agent"

    def reset(self, route_info):
        self.steps = 0

    def act(self, obs):
        self.steps += 1
        if self.steps > 20:
            raise RuntimeError("done")
        return np.array([0.0, 0.5, 0.0], dtype=np.float32)
'''


def test_a_custom_agent_of_the_current_folder_is_labelled_by_its_name(
    tmp_path, monkeypatch, capsys, request
):
    (tmp_path / "cli_eval_agent.py").write_text(AGENT_SOURCE)
    request.addfinalizer(lambda: sys.modules.pop("cli_eval_agent", None))
    monkeypatch.chdir(tmp_path)  # no PYTHONPATH: the module is found in the current folder
    base = ["evaluate", "--routes", "smoke", "--agent", "cli_eval_agent:MyAgent", "--quiet"]
    assert main([*base, "--route", "smoke/signal-left", "--out", "mine"]) == 0
    assert "my agent" in capsys.readouterr().out
    meta = json.loads((tmp_path / "mine" / "results.json").read_text())["meta"]
    assert (meta["label"], meta["agent"], meta["checkpoint"]) == (
        "my agent",
        "cli_eval_agent:MyAgent",
        None,
    )
    # --label is used as given, and file names derived from it stay safe.
    assert main([*base, "--out", "other", "--label", "a/../b:c"]) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "other" / "results.json").read_text())["meta"]["label"] == (
        "a/../b:c"
    )
    # The two runs cover different routes: refused in one line, ranked with --allow-mixed.
    assert main(["leaderboard", "mine", "other", "--out", "report"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot rank runs on different routes or seeds" in err
    assert "'my agent' (mine: 1 routes × seeds [0])" in err and "--allow-mixed" in err
    assert not (tmp_path / "report").exists()
    assert main(["leaderboard", "mine", "other", "--out", "report", "--allow-mixed", "--maps"]) == 0
    out = capsys.readouterr().out
    assert "1 × 1" in out and "2 × 1" in out and "± —" in out
    maps = sorted(p.name for p in (tmp_path / "report" / "maps").iterdir())
    assert len(maps) == 3 and all(":" not in name and " " not in name for name in maps)
    assert sum(name.startswith("my-agent-") for name in maps) == 1
    assert sum(name.startswith("a-..-b-c-") for name in maps) == 2
