"""The evaluator: reproducible records, resume after a kill, agent failures, LB1.0 fields."""

import json
from dataclasses import replace

import pytest

from pcsg_bench.agents.creep import CreepConfig
from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
from pcsg_bench.core.content_hash import content_hash
from pcsg_bench.leaderboard.evaluator import ENV_ID, EvalConfig, eval_plan, evaluate, plan_runs
from pcsg_bench.leaderboard.report import leaderboard_table
from pcsg_bench.leaderboard.results import build_results, load_results, make_route_record
from tests.leaderboard.checkpoint_agent import make_checkpoint

WALL_CLOCK = ("duration_system",)


def strip(records):
    out = []
    for r in records:
        d = r.to_json()
        for key in WALL_CLOCK:
            d["meta"].pop(key)
        out.append(d)
    return out


def completed_record(route_id: str):
    """A completed, clean expert record of a smoke route (written, not driven)."""
    return make_route_record(
        index=0,
        route_id=route_id,
        seed=0,
        suite="smoke",
        agent="expert",
        route_length_m=200.0,
        route_completion_pct=100.0,
        route_completion_m=200.0,
        completed=True,
        outside_route_lanes_pct=0.0,
        outside_route_lanes_m=0.0,
        events=[],
        duration_game=30.0,
        duration_system=1.0,
    )


def test_same_seeds_same_records(tmp_path):
    a = evaluate(
        EvalConfig(routes="smoke", agent="expert", out=str(tmp_path / "a"), seeds=2), progress=False
    )
    b = evaluate(
        EvalConfig(routes="smoke", agent="expert", out=str(tmp_path / "b"), seeds=2, workers=2),
        progress=False,
    )
    ra, rb = load_results(a).records, load_results(b).records
    assert len(ra) == 4
    assert strip(ra) == strip(rb)
    assert {r.seed for r in ra} == {0, 1}


def test_lb10_fields_are_present(tmp_path):
    path = evaluate(
        EvalConfig(routes="smoke", agent="no-rules", out=str(tmp_path / "e")), progress=False
    )
    doc = json.loads(path.read_text())
    cp = doc["_checkpoint"]
    assert cp["progress"] == [2, 2] and "global_record" in cp
    for rec in cp["records"]:
        assert rec["status"] == "Completed"
        assert set(rec["infractions"]) >= {"collisions_vehicle", "red_light", "stop_infraction"}
        assert {"score_route", "score_penalty", "score_composed"} <= set(rec["scores"])
        assert rec["meta"]["route_length"] > 100
    assert sum(len(r["infractions"]["stop_infraction"]) for r in cp["records"]) >= 1
    assert doc["per_seed"] and doc["aggregated"]


def test_a_crashing_agent_is_recorded_and_the_run_goes_on(tmp_path):
    path = evaluate(
        EvalConfig(
            routes="smoke",
            agent="tests.leaderboard.crashing_agent:CrashingAgent",
            out=str(tmp_path / "c"),
        ),
        progress=False,
    )
    records = load_results(path).records
    assert len(records) == 2
    for r in records:
        assert r.status == "Failed - Agent crashed"
        assert "boom at step 21" in r.error


def test_existing_results_need_resume_and_bad_names_fail(tmp_path):
    cfg = EvalConfig(
        routes="smoke", agent="random", out=str(tmp_path / "r"), route_ids=("smoke/stop-right",)
    )
    evaluate(cfg, progress=False)
    with pytest.raises(FileExistsError, match="--resume"):
        evaluate(cfg, progress=False)
    with pytest.raises(ValueError, match="valid suites"):
        EvalConfig(routes="nope", agent="expert", out="x")
    with pytest.raises(FileNotFoundError, match="checkpoint"):
        EvalConfig(routes="smoke", agent="pcsg", out="x", checkpoint=str(tmp_path / "missing"))


@pytest.mark.parametrize("old_version", [None, 2])
def test_resume_refuses_results_of_another_benchmark_version(tmp_path, old_version):
    old = completed_record("smoke/signal-left")
    data = build_results([old], suite="smoke", agent="expert", env_id=ENV_ID, total=2)
    if old_version is None:
        del data["meta"]["benchmark_version"]  # written before the field existed: version 1
    else:
        data["meta"]["benchmark_version"] = old_version  # v2: before LB1.0's scenarios
    path = write_json_atomic(tmp_path / "old" / "results.json", data)
    before = path.read_bytes()
    cfg = EvalConfig(routes="smoke", agent="expert", out=str(path.parent), resume=True)
    with pytest.raises(ValueError) as info:
        evaluate(cfg, progress=False)
    assert str(info.value) == (
        f"{path} holds results of benchmark version {old_version or 1}, but this is benchmark "
        f"version {BENCHMARK_VERSION}: they cannot be resumed into one evaluation; choose "
        "another --out (or delete the old results)"
    )
    assert path.read_bytes() == before


def test_plan_is_seed_major():
    runs = plan_runs(EvalConfig(routes="smoke", agent="expert", out="x", seeds=2))
    assert [(r.route_id, r.seed_index) for r in runs] == [
        ("smoke/signal-left", 0),
        ("smoke/stop-right", 0),
        ("smoke/signal-left", 1),
        ("smoke/stop-right", 1),
    ]
    assert len({r.reset_seed for r in runs}) == 4


THROTTLE_AGENT = "tests.leaderboard.checkpoint_agent:ThrottleAgent"
SIGNAL = ("smoke/signal-left",)


def test_label_and_checkpoint_are_recorded_and_two_checkpoints_rank_as_two_rows(tmp_path):
    best = make_checkpoint(tmp_path / "run" / "best", throttle=0.8)
    last = make_checkpoint(tmp_path / "run" / "last", throttle=0.3)
    docs = []
    for ckpt in (best, last):
        cfg = EvalConfig(
            routes="smoke",
            agent=THROTTLE_AGENT,
            checkpoint=str(ckpt),
            out=str(tmp_path / ckpt.name),
            route_ids=SIGNAL,
        )
        docs.append(load_results(evaluate(cfg, progress=False)))
    # The default label: the agent instance's name, "@", the checkpoint folder's name.
    assert [d.label for d in docs] == ["throttle@best", "throttle@last"]
    meta = docs[0].data["meta"]
    assert meta["label"] == meta["plan"]["label"] == "throttle@best"
    assert meta["checkpoint"] == {
        "path": str(best),
        "resolved": str(best.resolve()),
        "hash": content_hash(best),
    }
    assert docs[0].checkpoint.hash != docs[1].checkpoint.hash
    rows = leaderboard_table(docs)  # the same agent twice: two rows, not "in both"
    assert [(r.label, r.agent, r.runs) for r in rows] == [
        ("throttle@best", THROTTLE_AGENT, "1 × 1"),
        ("throttle@last", THROTTLE_AGENT, "1 × 1"),
    ]
    assert rows[0].metrics["route_completion"].mean > rows[1].metrics["route_completion"].mean


def test_an_explicit_label_is_used_and_a_resume_must_keep_label_and_checkpoint(tmp_path):
    ckpt = make_checkpoint(tmp_path / "ckpt", throttle=0.5)
    other = make_checkpoint(tmp_path / "other", throttle=0.5)
    kw = {"routes": "smoke", "agent": THROTTLE_AGENT, "out": str(tmp_path / "ev")}
    path = evaluate(
        EvalConfig(**kw, checkpoint=str(ckpt), route_ids=SIGNAL, label="mine v1"), progress=False
    )
    assert load_results(path).label == "mine v1"
    before = path.read_bytes()
    cases = [
        (
            {"checkpoint": str(ckpt), "label": "mine v2"},
            "label (results have 'mine v1', now 'mine v2')",
        ),
        ({"checkpoint": str(ckpt)}, "label (results have 'mine v1', now 'throttle@ckpt')"),
        ({"checkpoint": str(other), "label": "mine v1"}, "checkpoint (results have"),
    ]
    for change, says in cases:
        with pytest.raises(ValueError) as info:
            evaluate(EvalConfig(**kw, resume=True, **change), progress=False)
        assert "\n" not in str(info.value) and says in str(info.value)
        assert path.read_bytes() == before
    (ckpt / "throttle.json").write_text('{"throttle": 0.9}')  # same folder, other weights
    with pytest.raises(ValueError, match=r"checkpoint_hash \(results have 'sha256:"):
        evaluate(
            EvalConfig(**kw, resume=True, checkpoint=str(ckpt), label="mine v1"), progress=False
        )
    # Resuming the same plan extends it (here: the other smoke route).
    (ckpt / "throttle.json").write_text('{"throttle": 0.5}')
    evaluate(EvalConfig(**kw, resume=True, checkpoint=str(ckpt), label="mine v1"), progress=False)
    assert len(load_results(path).records) == 2


def test_bad_labels_are_refused():
    for bad, says in (("", "must not be empty"), ("a\nb", "one line"), ("x" * 201, "at most")):
        with pytest.raises(ValueError, match=says):
            EvalConfig(routes="smoke", agent="expert", out="x", label=bad)


def test_a_plan_written_before_labels_resumes_and_gets_the_label(tmp_path):
    cfg = EvalConfig(
        routes="smoke", agent="expert", out=str(tmp_path), route_ids=SIGNAL, resume=True
    )
    old = completed_record(SIGNAL[0])
    plan = eval_plan(cfg)
    del plan["label"], plan["creep"]  # neither existed then
    data = build_results([old], suite="smoke", agent="expert", env_id=ENV_ID, plan=plan)
    del data["meta"]["label"], data["meta"]["checkpoint"]
    path = write_json_atomic(tmp_path / "results.json", data)
    evaluate(replace(cfg, label="expert v2"), progress=False)  # nothing left to drive
    doc = load_results(path)
    assert doc.records[0].to_json() == old.to_json()
    assert doc.label == doc.data["meta"]["plan"]["label"] == "expert v2"


def test_creep_is_for_checkpoint_agents_and_is_recorded_in_the_plan(tmp_path):
    with pytest.raises(ValueError, match=r"creep drives the checkpoint agents .* not 'expert'"):
        EvalConfig(routes="smoke", agent="expert", out=str(tmp_path), creep=True)
    kw = {"routes": "smoke", "agent": "pcsg", "out": str(tmp_path), "route_ids": SIGNAL}
    plain, creeping = eval_plan(EvalConfig(**kw)), eval_plan(EvalConfig(**kw, creep=True))
    assert plain["creep"] is None and creeping["creep"]["standing_s"] == 45.0
    assert creeping["label"] == plain["label"] + "+creep" == "pcsg@pcsg-small+creep"
    own = eval_plan(EvalConfig(**kw, agent_kwargs={"creep": CreepConfig(standing_s=30.0)}))
    assert own["creep"]["standing_s"] == 30.0  # a Python caller's thresholds are the recorded ones
    # A resume may not switch creeping on (nor off) under recorded runs.
    record = replace(completed_record(SIGNAL[0]), agent="pcsg")
    data = build_results([record], suite="smoke", agent="pcsg", env_id=ENV_ID, plan=plain)
    path = write_json_atomic(tmp_path / "results.json", data)
    before = path.read_bytes()
    with pytest.raises(ValueError, match=r"creep \(results have None, now \{"):
        evaluate(EvalConfig(**kw, creep=True, resume=True, label=plain["label"]), progress=False)
    assert path.read_bytes() == before


def test_a_resume_with_nothing_left_keeps_the_recorded_sensors(tmp_path):
    ckpt = make_checkpoint(tmp_path / "ckpt", 0.5)
    config = EvalConfig(
        routes="smoke",
        agent="tests.leaderboard.checkpoint_agent:SensingThrottleAgent",
        checkpoint=str(ckpt),
        out=str(tmp_path / "ev"),
    )
    path = evaluate(config, progress=False)
    first = path.read_bytes()
    assert json.loads(first)["sensors"] == ["small"]
    evaluate(replace(config, resume=True), progress=False)  # every run is done already
    assert path.read_bytes() == first


def test_a_shorter_blocked_timeout_ends_a_standing_route_sooner_and_is_in_the_plan(tmp_path):
    kw = {
        "routes": "smoke",
        "agent": "tests.leaderboard.checkpoint_agent:StandingAgent",
        "route_ids": SIGNAL,
    }
    assert eval_plan(EvalConfig(**kw, out=str(tmp_path / "lb")))["blocked_time"] is None
    short = EvalConfig(**kw, out=str(tmp_path / "short"), blocked_time=3.0)
    doc = load_results(evaluate(short, progress=False))
    (record,) = doc.records
    assert record.status == "Failed - Agent got blocked"
    assert 3.0 <= record.meta.duration_game <= 3.5, record.meta
    assert doc.data["meta"]["plan"]["blocked_time"] == 3.0
    with pytest.raises(ValueError, match=r"blocked_time \(results have 3.0, now 5.0\)"):
        evaluate(replace(short, blocked_time=5.0, resume=True), progress=False)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="blocked_time must be finite and > 0"):
            EvalConfig(**kw, out="x", blocked_time=bad)
