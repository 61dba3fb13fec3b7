"""Resuming an evaluation cannot lose or mix records: the plan in results.json is checked."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from pcsg_bench.leaderboard.evaluator import ENV_ID, EvalConfig, eval_plan, evaluate
from pcsg_bench.leaderboard.results import load_results, write_results
from tests.leaderboard.sample_records import record

STOP, SIGNAL = "smoke/stop-right", "smoke/signal-left"


def _record(index: int, route_id: str, seed: int, agent: str = "random"):
    """A half-driven record of the smoke suite (not driven: resume checks come first)."""
    base = record(index, route_id=route_id, seed=seed, rc=50.0, completed=False, agent=agent)
    return replace(base, suite="smoke")


def _results(out: Path, runs: list[tuple[str, int]], plan_of: EvalConfig | None) -> Path:
    """A finished results.json holding ``runs`` (with ``plan_of``'s plan, or none: old files)."""
    records = [
        _record(i, rid, seed, plan_of.agent if plan_of else "random")
        for i, (rid, seed) in enumerate(runs)
    ]
    plan = eval_plan(plan_of) if plan_of is not None else None
    agent = plan_of.agent if plan_of else "random"
    return write_results(
        out / "results.json", records, suite="smoke", agent=agent, env_id=ENV_ID, plan=plan
    )


def _cfg(out: Path, **kw) -> EvalConfig:
    kw.setdefault("agent", "random")
    return EvalConfig(routes="smoke", out=str(out), resume=True, **kw)


FOUR = [(SIGNAL, 0), (STOP, 0), (SIGNAL, 1), (STOP, 1)]  # the plan order: seed-major, suite order


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"seeds": 1}, "seeds (results have 2, now fewer: 1)"),
        ({"seeds": 2, "route_ids": (STOP,)}, "route_ids (now without ['smoke/signal-left'])"),
        ({"seeds": 2, "agent": "no-rules"}, "agent (results have 'random', now 'no-rules')"),
    ],
)
def test_a_resume_that_would_drop_or_mix_records_is_refused(tmp_path, change, says):
    path = _results(tmp_path, FOUR, _cfg(tmp_path, seeds=2))
    before = path.read_bytes()
    with pytest.raises(ValueError) as info:
        evaluate(_cfg(tmp_path, **change), progress=False)
    message = str(info.value)
    assert "\n" not in message and says in message and "cannot resume" in message
    assert path.read_bytes() == before


def test_another_checkpoint_path_or_content_is_refused(tmp_path):
    ckpt = tmp_path / "ckpt"
    ckpt.mkdir()
    (ckpt / "model.pt").write_bytes(b"weights A")
    out = tmp_path / "ev"
    _results(out, [(STOP, 0)], _cfg(out, agent="pcsg", checkpoint=str(ckpt)))
    (ckpt / "model.pt").write_bytes(b"weights B")
    with pytest.raises(ValueError, match=r"checkpoint_hash \(results have 'sha256:"):
        evaluate(_cfg(out, agent="pcsg", checkpoint=str(ckpt)), progress=False)
    other = tmp_path / "other"
    other.mkdir()
    with pytest.raises(ValueError, match=r"plan differs in checkpoint \(results have"):
        evaluate(_cfg(out, agent="pcsg", checkpoint=str(other)), progress=False)


def test_extending_seeds_and_routes_keeps_every_record(tmp_path):
    path = _results(tmp_path, [(STOP, 0)], _cfg(tmp_path, route_ids=(STOP,)))
    old = load_results(path).records[0]
    evaluate(_cfg(tmp_path, seeds=2), progress=False)  # both routes, two seeds
    doc = load_results(path)
    assert [(r.index, r.route_id, r.seed) for r in doc.records] == [
        (i, rid, seed) for i, (rid, seed) in enumerate(FOUR)
    ]
    # The earlier record is kept unchanged, but for its index: its place in the extended plan.
    assert doc.records[1].to_json() == {**old.to_json(), "index": 1}
    assert doc.data["meta"]["plan"]["seeds"] == 2
    assert doc.data["meta"]["plan"]["route_ids"] == [SIGNAL, STOP]
    assert doc.entry_status != "Started"


def test_old_results_without_a_plan_resume_but_never_drop_records(tmp_path):
    path = _results(tmp_path, FOUR, None)
    data = json.loads(path.read_text())
    assert "plan" not in data["meta"]
    with pytest.raises(ValueError, match="2 of its records are not in the new plan"):
        evaluate(_cfg(tmp_path, seeds=1), progress=False)
    evaluate(_cfg(tmp_path, seeds=2), progress=False)  # nothing to drive: all four are there
    doc = load_results(path)
    assert len(doc.records) == 4 and doc.data["meta"]["plan"]["seeds"] == 2
