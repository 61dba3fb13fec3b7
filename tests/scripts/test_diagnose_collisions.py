"""``scripts/diagnose_collisions.py``: replaying an evaluation's run and classifying a collision."""

import json
from pathlib import Path

from pcsg_bench.leaderboard.evaluator import EvalConfig, evaluate
from tests.scripts.script_module import load_script


def test_geometry_classes() -> None:
    classify = load_script("diagnose_collisions").classify
    assert classify(8.0, 0.5, 4.0) == "rear-end"  # ahead on the axis, same heading
    assert classify(8.0, 0.5, 175.0) == "head-on"
    assert classify(9.0, -6.0, 100.0) == "crossing"  # from the right, across the path
    assert classify(-5.0, 0.3, 2.0) == "crossing"  # behind: not the ego's rear-end
    assert classify(None, None, None) == "unknown"


def test_a_replay_is_the_evaluated_run_step_for_step(tmp_path: Path) -> None:
    # The rule-blind follower runs the smoke route's red light: the replay with the evaluator's
    # reset seed (1000 * seed + route index) meets the event at the recorded time.
    out = evaluate(
        EvalConfig(routes="smoke", agent="route_follower", seeds=2, out=str(tmp_path / "ev")),
        progress=False,
    )
    script = load_script("diagnose_collisions")
    from pcsg_bench.agents.registry import make_agent
    from pcsg_bench.envs.suites import get_suite

    doc = json.loads(Path(out).read_text())
    ids = list(get_suite("smoke").route_ids)
    record = next(r for r in doc["_checkpoint"]["records"] if r["seed"] == 1)
    kind = record["events"][0]["type"]
    rep = script.replay(record, ids, make_agent("route_follower"), kind, lookback_s=1.0)
    assert rep is not None and rep.replayed_time_s == rep.recorded_time_s
    assert rep.seed == 1 and rep.lookback_s == 1.0 and rep.geometry == "unknown"
