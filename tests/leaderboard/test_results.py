"""Tests of the LB1.0 results.json document (pcsg_bench.leaderboard.results)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
from pcsg_bench.core.events import make_event
from pcsg_bench.leaderboard import metrics as m
from pcsg_bench.leaderboard.labels import CheckpointRef
from pcsg_bench.leaderboard.metrics_lb2 import LB2_METRICS_VERSION
from pcsg_bench.leaderboard.results import (
    LB_LABELS,
    InconsistentScoresError,
    RouteRecord,
    build_results,
    load_results,
    records_from_results,
    write_results,
)
from tests.leaderboard.sample_records import record, suite_records


def lb10_parse(data: dict) -> dict:
    """An independent reader that uses only what LB1.0 tooling (TransFuser's parser) reads."""
    records = data["_checkpoint"]["records"]
    km = 0.0
    totals = dict.fromkeys(data["_checkpoint"]["global_record"]["infractions"], 0.0)
    offroad_km = 0.0
    for rec in records:
        km += rec["scores"]["score_route"] / 100.0 * rec["meta"]["route_length"] / 1000.0
        for name in totals:
            totals[name] += len(rec["infractions"][name])
        for msg in rec["infractions"]["outside_route_lanes"]:
            offroad_km += float(re.findall(r"\d+\.\d+", msg)[0]) / 1000.0
    n = len(records)
    return {
        "statuses": [rec["status"] for rec in records],
        "ds": sum(rec["scores"]["score_composed"] for rec in records) / n,
        "rc": sum(rec["scores"]["score_route"] for rec in records) / n,
        "is": sum(rec["scores"]["score_penalty"] for rec in records) / n,
        "per_km": {k: v / km for k, v in totals.items()},
        "offroad_pct": 100.0 * offroad_km / km,
        "values": dict(zip(data["labels"], map(float, data["values"]), strict=True)),
    }


def test_results_json_is_readable_by_lb10_tooling(tmp_path):
    recs = suite_records()
    path = write_results(
        tmp_path / "out" / "results.json",
        recs,
        suite="mini",
        agent="agent_a",
        env_id="PCSGUrban-v0",
        sensors=["carla_camera", "carla_lidar"],
    )
    data = json.loads(path.read_text())
    p = lb10_parse(data)
    assert p["statuses"] == [
        "Completed",
        "Failed - Agent got blocked",
        "Completed",
        "Failed - Agent deviated from the route",
    ]
    g = data["_checkpoint"]["global_record"]
    assert g["index"] == -1 and g["route_id"] == -1 and g["status"] == "Failed"
    assert g["meta"]["exceptions"] == [
        ["r1", 1, "Failed - Agent got blocked"],
        ["r1", 3, "Failed - Agent deviated from the route"],
    ]
    assert g["scores"]["score_composed"] == pytest.approx(p["ds"])
    assert g["scores"]["score_route"] == pytest.approx(p["rc"])
    assert g["scores"]["score_penalty"] == pytest.approx(p["is"])
    # driven km = 1 + 0.1 + 1 + 0.25 = 2.35
    assert g["infractions"]["red_light"] == pytest.approx(1 / 2.35)
    for key, value in p["per_km"].items():
        assert g["infractions"][key] == pytest.approx(value)
    assert p["offroad_pct"] == pytest.approx(100 * 0.010 / 2.35)
    assert data["labels"] == list(LB_LABELS)
    assert p["values"]["Avg. driving score"] == pytest.approx(round(p["ds"], 3))
    assert p["values"]["Collisions with vehicles"] == pytest.approx(round(1 / 2.35, 3))
    assert all(re.fullmatch(r"\d+\.\d{3}", v) for v in data["values"])
    assert data["_checkpoint"]["progress"] == [4, 4]
    assert data["sensors"] == ["carla_camera", "carla_lidar"]
    # LB1.0 flags any status containing "Agent" (blocked, deviated) as agent errors.
    assert data["entry_status"] == "Finished with agent errors" and data["eligible"] is True
    std = g["scores_std_dev"]
    assert std["score_route"] == pytest.approx(m.sample_std([100.0, 20.0, 100.0, 50.0]))


def test_per_seed_and_aggregated_blocks():
    doc = build_results(
        suite_records(),
        suite="mini",
        agent="agent_a",
        env_id="PCSGUrban-v0",
        package_version="9.9.9",
    )
    ds0 = (100.0 * 0.7 + 20.0 * 0.6 * 0.92) / 2
    ds1 = (100.0 + 50.0) / 2
    assert doc["per_seed"]["0"]["driving_score"]["mean"] == pytest.approx(ds0)
    assert doc["per_seed"]["1"]["driving_score"]["mean"] == pytest.approx(ds1)
    assert doc["per_seed"]["0"]["per_km"]["collisions_vehicle"] == pytest.approx(1 / 1.1)
    assert doc["per_seed"]["1"]["status_counts"]["deviated"] == 1
    agg = doc["aggregated"]
    assert agg["driving_score"]["mean"] == pytest.approx((ds0 + ds1) / 2)
    assert agg["driving_score"]["std"] == pytest.approx(m.sample_std([ds0, ds1]))
    assert agg["status_blocked"]["mean"] == pytest.approx(0.25)
    assert doc["meta"] == {
        "suite": "mini",
        "agent": "agent_a",
        "label": "agent_a",
        "checkpoint": None,
        "env_id": "PCSGUrban-v0",
        "package_version": "9.9.9",
        "metrics_version": m.METRICS_VERSION,
        "metrics_version_lb2": LB2_METRICS_VERSION,
        "benchmark_version": BENCHMARK_VERSION,
        "seeds": [0, 1],
        "route_length": "dense route length [m]",
        "infractions_per_km": "pooled: sum(count) / sum(RC/100 * route_length / 1000)",
    }


def test_entry_status_rules():
    done = [record(0, route_id="a"), record(1, route_id="b")]
    kw = {"suite": "mini", "agent": "agent_a", "env_id": "e"}
    d = build_results(done, **kw)
    assert (d["entry_status"], d["eligible"]) == ("Finished", True)
    assert d["_checkpoint"]["global_record"]["status"] == "Completed"
    assert d["_checkpoint"]["global_record"]["meta"] == {}
    d = build_results(done, total=3, **kw)
    assert (d["entry_status"], d["eligible"], d["_checkpoint"]["progress"]) == (
        "Finished with missing data",
        False,
        [2, 3],
    )
    d = build_results(done, total=3, finished=False, **kw)
    assert (d["entry_status"], d["eligible"]) == ("Started", False)
    d = build_results([], total=3, finished=False, **kw)
    assert d["_checkpoint"] == {"global_record": {}, "progress": [0, 3], "records": []}
    one = build_results(done[:1], **kw)["_checkpoint"]["global_record"]["scores_std_dev"]
    assert one == {"score_route": "NaN", "score_penalty": "NaN", "score_composed": "NaN"}
    with pytest.raises(ValueError, match="smaller than"):
        build_results(done, total=1, **kw)
    with pytest.raises(ValueError, match="duplicate record index"):
        build_results([record(0, route_id="a"), record(0, route_id="b")], **kw)
    with pytest.raises(ValueError, match="duplicate record for route"):
        build_results([record(0, route_id="a"), record(1, route_id="a")], **kw)
    with pytest.raises(ValueError, match="agent 'agent_b'"):
        build_results([record(0, agent="agent_b")], **kw)


def test_write_load_round_trip_and_atomicity(tmp_path):
    recs = suite_records()
    path = tmp_path / "results.json"
    write_results(
        path, recs[:2], suite="mini", agent="agent_a", env_id="e", total=4, finished=False
    )
    write_results(path, recs, suite="mini", agent="agent_a", env_id="e")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]  # no temp files left
    doc = load_results(tmp_path)  # a folder resolves to folder/results.json
    assert doc.path == path
    assert list(doc.records) == recs
    assert records_from_results(doc) == recs
    assert records_from_results(json.loads(path.read_text())) == recs
    assert (doc.suite, doc.agent, doc.env_id) == ("mini", "agent_a", "e")
    assert (doc.entry_status, doc.eligible, doc.progress) == (
        "Finished with agent errors",
        True,
        (4, 4),
    )
    before = path.read_bytes()
    with pytest.raises(ValueError):
        write_json_atomic(path, {"x": float("nan")})
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]


def test_load_errors_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope\.json"):
        load_results(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match=r"bad\.json: not valid JSON"):
        load_results(bad)
    bad.write_text(json.dumps({"values": []}))
    with pytest.raises(ValueError, match=r"no _checkpoint\.records"):
        load_results(bad)
    data = build_results(suite_records(), suite="mini", agent="agent_a", env_id="e")
    data["_checkpoint"]["records"][2]["scores"]["score_route"] = 140.0
    bad.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"record 2 \(route_id 'r0'\).*score_route"):
        load_results(bad)


def test_agent_name_falls_back_to_folder_for_plain_lb10_files(tmp_path):
    data = build_results(suite_records(), suite="mini", agent="agent_a", env_id="e")
    del data["meta"]
    for rec in data["_checkpoint"]["records"]:
        rec["agent"] = ""
    folder = tmp_path / "transfuser_run"
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps(data))
    doc = load_results(folder)
    assert doc.agent == "transfuser_run" and doc.suite == "mini" and doc.env_id == ""


def tampered(path, edit) -> None:
    """Write the suite records to ``path`` and apply ``edit`` to the raw document."""
    data = build_results(suite_records(), suite="mini", agent="agent_a", env_id="e")
    edit(data)
    path.write_text(json.dumps(data))


def test_tampered_penalty_is_rejected_on_load(tmp_path):
    path = tmp_path / "results.json"

    def cheat(data):  # forget record 1's collision and off-road, keeping DS = RC × P
        s = data["_checkpoint"]["records"][1]["scores"]
        s["score_penalty"], s["score_composed"] = 1.0, s["score_route"]

    tampered(path, cheat)
    # r1 seed 0: one vehicle collision (0.6) and 8 % off-road (0.92).
    with pytest.raises(ValueError) as info:
        load_results(path)
    assert str(info.value) == (
        f"{path}: record 1 (route 'r1', seed 0): score_penalty 1.0 does not match its "
        "infractions (expected 0.552 ± 3e-05, its off-road % being rounded)"
    )
    assert isinstance(info.value, InconsistentScoresError)
    with pytest.raises(InconsistentScoresError, match=r"record 1 \(route 'r1', seed 0\)"):
        records_from_results(json.loads(path.read_text()))


def test_tampered_driving_score_is_rejected_on_load(tmp_path):
    path = tmp_path / "results.json"

    def cheat(data):
        data["_checkpoint"]["records"][0]["scores"]["score_composed"] = 100.0

    tampered(path, cheat)
    with pytest.raises(
        ValueError,
        match=r"results\.json: record 0 \(route 'r0', seed 0\): score_composed 100\.0 does not "
        r"match max\(score_route × score_penalty, 0\) \(expected 70\)",
    ):
        load_results(path)

    def cheat_both(data):  # a consistent-looking pair that still ignores the red light
        s = data["_checkpoint"]["records"][0]["scores"]
        s["score_penalty"], s["score_composed"] = 1.0, 100.0

    tampered(path, cheat_both)
    with pytest.raises(ValueError, match=r"score_penalty 1\.0 does not match .*expected 0\.7\)"):
        load_results(path)


def test_completed_needs_full_route_completion_and_offroad_pct_its_message(tmp_path):
    path = tmp_path / "results.json"

    def short_completed(data):
        s = data["_checkpoint"]["records"][2]["scores"]
        s["score_route"] = s["score_composed"] = 97.0

    tampered(path, short_completed)
    with pytest.raises(
        ValueError, match=r"record 2 \(route 'r0', seed 1\): status 'Completed' needs score_route"
    ):
        load_results(path)

    def hide_offroad(data):  # zero the off-road % and raise P to match, message kept
        r = data["_checkpoint"]["records"][1]
        r["outside_route_lanes_pct"] = 0.0
        r["scores"]["score_penalty"] = 0.6
        r["scores"]["score_composed"] = r["scores"]["score_route"] * 0.6

    tampered(path, hide_offroad)
    with pytest.raises(
        ValueError, match=r"outside_route_lanes_pct 0\.0 does not match its off-road"
    ):
        load_results(path)


def test_round_trip_with_full_precision_floats_loads_exactly(tmp_path):
    pl = {"id": 1, "type": "traffic.traffic_light"}
    events = [make_event("red_light", t, (1.0, t), pl) for t in (1.0, 2.0, 3.0)]
    events += [make_event("collisions_layout", 4.0, (0.3, 0.7), {"id": 9, "type": "static.prop"})]
    recs = [
        record(
            0,
            route_id="a",
            rc=100.0 / 3.0,
            completed=False,
            events=events,
            offroad_m=0.1,
            offroad_pct=100.0 / 3.0,
        ),
        record(1, route_id="b", rc=99.5, completed=True, offroad_m=2.0, offroad_pct=0.004999),
        record(
            2,
            route_id="c",
            rc=12.345678901234567,
            completed=False,
            offroad_m=1e-3,
            offroad_pct=1e-7,
        ),
    ]
    path = write_results(tmp_path / "results.json", recs, suite="mini", agent="agent_a", env_id="e")
    doc = load_results(path)
    assert list(doc.records) == recs
    assert [r.to_json() for r in doc.records] == [r.to_json() for r in recs]
    assert doc.benchmark_version == BENCHMARK_VERSION
    # Every record the project builds survives a JSON round trip, rounding edges included.
    rng = np.random.default_rng(0)
    kinds = ["collisions_pedestrian", "collisions_vehicle", "collisions_layout", "red_light"]
    for i, pct in enumerate([0.125, 0.005, 99.995, 100.0, *rng.uniform(0, 100, 200)]):
        other = {"id": 1, "type": "walker.pedestrian"}
        evs = [make_event(kinds[j % 4], float(j), (0, 0), other) for j in range(i % 7)]
        r = record(
            i,
            rc=float(rng.uniform(0, 100)),
            completed=False,
            events=evs,
            offroad_m=1.0,
            offroad_pct=float(pct),
        )
        assert RouteRecord.from_json(json.loads(json.dumps(r.to_json()))) == r


def test_benchmark_version_is_written_and_read_back(tmp_path):
    path = write_results(
        tmp_path / "results.json", suite_records(), suite="mini", agent="agent_a", env_id="e"
    )
    data = json.loads(path.read_text())
    assert data["meta"]["benchmark_version"] == BENCHMARK_VERSION == 3
    assert load_results(path).benchmark_version == 3
    del data["meta"]["benchmark_version"]  # files written before the field existed
    path.write_text(json.dumps(data))
    assert load_results(path).benchmark_version == 1
    del data["meta"]  # a plain LB1.0 file
    path.write_text(json.dumps(data))
    assert load_results(path).benchmark_version == 1
    for bad in ("2", 0, True, 1.5):
        data["meta"] = {"benchmark_version": bad}
        path.write_text(json.dumps(data))
        with pytest.raises(ValueError, match=r"results\.json: meta\.benchmark_version must be"):
            load_results(path)


def test_the_record_names_are_still_importable_from_results():
    from pcsg_bench.leaderboard import records, results

    for name in (
        "InconsistentScoresError",
        "RouteMeta",
        "RouteRecord",
        "Scores",
        "make_route_record",
        "route_status",
        "SCORE_REL_TOL",
        "SCORE_ABS_TOL",
        "OFFROAD_PCT_ROUNDING",
    ):
        assert getattr(results, name) is getattr(records, name)
    assert results.RouteRecord is RouteRecord
    for name in results.__all__:
        assert hasattr(results, name)


def test_label_and_checkpoint_are_written_and_older_files_get_the_default(tmp_path):
    recs = [record(0)]
    ckpt = CheckpointRef("runs/pcsg/best", "/abs/runs/pcsg/best", "sha256:ab")
    kw = {"suite": "mini", "agent": "agent_a", "env_id": "e"}
    doc = load_results(write_results(tmp_path / "a.json", recs, **kw, checkpoint=ckpt))
    assert doc.data["meta"]["label"] == doc.label == "agent_a@best"
    assert doc.data["meta"]["checkpoint"] == ckpt.to_json() and doc.checkpoint == ckpt
    doc = load_results(write_results(tmp_path / "b.json", recs, **kw, label="mine"))
    assert (doc.label, doc.checkpoint, doc.data["meta"]["checkpoint"]) == ("mine", None, None)
    # Written before labels existed: the agent, plus the checkpoint's name from meta.plan.
    plan = {"agent": "agent_a", "checkpoint": "/abs/run/last", "checkpoint_hash": "sha256:cd"}
    for name, extra, label in (("c", {}, "agent_a"), ("d", {"plan": plan}, "agent_a@last")):
        data = build_results(recs, **kw)
        del data["meta"]["label"], data["meta"]["checkpoint"]
        data["meta"].update(extra)
        doc = load_results(write_json_atomic(tmp_path / f"{name}.json", data))
        assert doc.label == label
    assert doc.checkpoint == CheckpointRef("/abs/run/last", "/abs/run/last", "sha256:cd")
    data["meta"]["label"] = "two\nlines"
    with pytest.raises(ValueError, match=r"e\.json: label must be one line"):
        load_results(write_json_atomic(tmp_path / "e.json", data))
    data["meta"]["label"], data["meta"]["checkpoint"] = "ok", {"path": "p"}
    with pytest.raises(ValueError, match=r"f\.json: meta\.checkpoint\.resolved must be a string"):
        load_results(write_json_atomic(tmp_path / "f.json", data))
