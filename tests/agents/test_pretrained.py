"""The shipped P-CSG: hash-checked loading, the default checkpoint of ``--agent pcsg``, and (slow)
the scores that ``results/`` records for it, driven again."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pcsg_bench.agents import load_pretrained
from pcsg_bench.agents import pretrained as pretrained_module
from pcsg_bench.agents.controller import ControllerConfig
from pcsg_bench.agents.driving import PCSGAgent
from pcsg_bench.agents.pretrained import PRETRAINED, pretrained_checkpoint
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.cli.agent_checks import check_agent
from pcsg_bench.cli.common import CLIError
from pcsg_bench.core.content_hash import content_hash
from pcsg_bench.core.events import LB2_INFRACTION_KEYS
from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from pcsg_bench.leaderboard.results import load_results
from pcsg_bench.snapshots import capture_frame

REPO = Path(__file__).resolve().parents[2]
MAX_SHIPPED_BYTES = 15 * 2**20


def test_the_shipped_pcsg_loads_hash_checked_and_small() -> None:
    folder = pretrained_checkpoint("pcsg-small")
    assert content_hash(folder) == PRETRAINED["pcsg-small"].content_hash
    assert sum(f.stat().st_size for f in folder.iterdir()) <= MAX_SHIPPED_BYTES
    agent = load_pretrained("pcsg-small")
    assert isinstance(agent, PCSGAgent) and agent.sensors == "small"
    # It is the checkpoint the reproduction chose and evaluated (the hash results/ records).
    source = REPO / PRETRAINED["pcsg-small"].source
    choice = json.loads((source / "choice.json").read_text())
    evaluated = json.loads((source / "eval" / "results.json").read_text())
    assert evaluated["meta"]["checkpoint"]["hash"] == content_hash(folder), choice


def test_a_changed_or_unknown_pretrained_model_is_refused(tmp_path, monkeypatch) -> None:
    copy = tmp_path / "pcsg-small"
    shutil.copytree(pretrained_checkpoint("pcsg-small"), copy)
    config = json.loads((copy / "config.json").read_text())
    config["metadata"] = {**config.get("metadata", {}), "edited": True}
    (copy / "config.json").write_text(json.dumps(config))
    monkeypatch.setattr(pretrained_module, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(ValueError, match="changed or damaged"):
        load_pretrained("pcsg-small")
    shutil.rmtree(copy)
    with pytest.raises(FileNotFoundError, match="missing from this installation"):
        load_pretrained("pcsg-small")
    with pytest.raises(ValueError, match="the shipped ones: \\['pcsg-small'\\]"):
        load_pretrained("pcsg-huge")


def test_evaluate_pcsg_without_a_checkpoint_drives_the_shipped_one(tmp_path) -> None:
    config = EvalConfig(routes="smoke", agent="pcsg", out=str(tmp_path / "e"))
    assert Path(config.checkpoint) == pretrained_checkpoint("pcsg-small")
    explicit = EvalConfig(routes="smoke", agent="pcsg", out="x", checkpoint=str(tmp_path))
    assert explicit.checkpoint == str(tmp_path)  # a given checkpoint is kept


def test_make_agent_pcsg_without_a_checkpoint_is_the_shipped_one() -> None:
    agent = make_agent("pcsg")
    assert agent.checkpoint == pretrained_checkpoint("pcsg-small")
    check_agent("pcsg", takes_checkpoint=False)  # pcsg-bench drive --agent pcsg works
    with pytest.raises(CLIError, match="needs --checkpoint"):
        check_agent("late_fusion")  # nothing shipped: still refused


def test_render_drives_the_shipped_pcsg_with_its_own_sensors() -> None:
    snap = capture_frame("smoke", 0, 2, agent_name="pcsg")  # pcsg-bench render --agent pcsg
    assert snap.sensors == "small" and snap.camera.shape == (96, 128, 3)


@pytest.mark.slow
def test_the_shipped_pcsg_scores_what_results_records(tmp_path) -> None:
    """One route of the recorded ``town05-long-like`` evaluation, driven again: the same record."""
    recorded = load_results(REPO / PRETRAINED["pcsg-small"].scores / "results.json")
    assert recorded.checkpoint.hash == PRETRAINED["pcsg-small"].content_hash
    # The quickest seed-0 run of the recorded evaluation (simulated seconds): one run to drive.
    seed0 = [r for r in recorded.records if r.seed == 0]
    first = min(seed0, key=lambda r: (r.to_json()["meta"]["duration_game"], r.route_id))
    config = EvalConfig(
        routes="town05-long-like",
        agent="pcsg",
        out=str(tmp_path / "again"),
        route_ids=(first.route_id,),
        seeds=1,
        # The recorded runs predate the controller's deviations from TransFuser's (issue 27).
        agent_kwargs={"controller": ControllerConfig.transfuser()},
    )
    again = {
        (r.route_id, r.seed): r for r in load_results(evaluate(config, progress=False)).records
    }
    rerun = again[(first.route_id, first.seed)].to_json()
    expected = first.to_json()
    for record in (rerun, expected):
        record["meta"].pop("duration_system")  # wall clock
        record.pop("index")  # the run's place in its plan (here a plan of one)
        record.pop("agent")  # the label: the controller override is named in it
    if "scores_lb2" not in expected:  # recorded before leaderboard 2.0's scores: LB1.0's only
        for key in ("infractions_lb2", "scores_lb2", "efficiency_pct", "comfort"):
            rerun.pop(key)
        rerun["events"] = [e for e in rerun["events"] if e["type"] not in LB2_INFRACTION_KEYS]
    assert rerun == expected
