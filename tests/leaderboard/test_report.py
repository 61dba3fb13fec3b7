"""Tests of the leaderboard report (pcsg_bench.leaderboard.report)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
from pcsg_bench.core.events import make_event
from pcsg_bench.leaderboard.labels import CheckpointRef
from pcsg_bench.leaderboard.report import (
    PAPER_COLUMNS,
    check_benchmark_versions,
    format_table,
    leaderboard_table,
    load_results,
    make_report,
    plot_route_map,
)
from pcsg_bench.leaderboard.results import (
    RouteRecord,
    make_route_record,
    write_results,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def rec(index: int, agent: str, seed: int, route_id: str, rc: float, events=()) -> RouteRecord:
    return make_route_record(
        index=index,
        route_id=route_id,
        seed=seed,
        suite="mini",
        agent=agent,
        route_length_m=1000.0,
        route_completion_pct=rc,
        route_completion_m=10.0 * rc,
        completed=rc == 100.0,
        outside_route_lanes_pct=0.0,
        outside_route_lanes_m=0.0,
        events=list(events),
        duration_game=60.0,
        duration_system=2.0,
    )


def write_agents(tmp_path):
    """Agent A (seeds 0-2, two result folders) and agent B (one seed)."""
    veh = {"id": 2, "type": "vehicle.car"}
    # A: per seed, route r0 completed clean, r1 at RC 40/50/60 with one vehicle collision.
    a = []
    for seed, rc in ((0, 40.0), (1, 50.0), (2, 60.0)):
        a.append(rec(2 * seed, "A", seed, "r0", 100.0))
        a.append(
            rec(
                2 * seed + 1,
                "A",
                seed,
                "r1",
                rc,
                [
                    make_event("collisions_vehicle", 5.0, (10.0, 0.0), veh),
                    make_event("route_dev", 50.0, (20.0, 5.0)),
                ],
            )
        )
    write_results(tmp_path / "A1" / "results.json", a[:4], suite="mini", agent="A", env_id="e")
    write_results(tmp_path / "A2" / "results.json", a[4:], suite="mini", agent="A", env_id="e")
    b = [
        rec(0, "B", 0, "r0", 30.0, [make_event("vehicle_blocked", 200.0, (3.0, 0.0))]),
        rec(1, "B", 0, "r1", 10.0, [make_event("route_timeout", 400.0, (1.0, 0.0))]),
    ]
    write_results(tmp_path / "B" / "results.json", b, suite="mini", agent="B", env_id="e")
    return [tmp_path / "A1", tmp_path / "A2", tmp_path / "B"]


def test_leaderboard_rows_merge_seeds_and_sort_by_ds(tmp_path):
    rows = leaderboard_table([load_results(d) for d in write_agents(tmp_path)], allow_mixed=True)
    assert [r.agent for r in rows] == ["A", "B"] and [r.label for r in rows] == ["A", "B"]
    a, b = rows
    assert (a.n_seeds, a.n_records, b.n_seeds, b.n_records) == (3, 6, 1, 2)
    assert (a.n_routes, a.runs, b.runs) == (2, "2 × 3", "2 × 1")
    # A per-seed DS = (100 + 0.6 rc) / 2 = 62, 65, 68 -> 65 ± 3.
    assert a.metrics["driving_score"].mean == pytest.approx(65.0)
    assert a.metrics["driving_score"].std == pytest.approx(3.0)
    assert a.metrics["route_completion"].mean == pytest.approx(75.0)
    assert a.metrics["infraction_score"].mean == pytest.approx(0.8)
    # per seed: 1 collision over 1 + rc/100 km, pooled.
    per_km = [1 / 1.4, 1 / 1.5, 1 / 1.6]
    assert a.metrics["collisions_vehicle_per_km"].mean == pytest.approx(np.mean(per_km))
    assert a.metrics["collisions_vehicle_per_km"].std == pytest.approx(np.std(per_km, ddof=1))
    assert b.metrics["driving_score"].mean == pytest.approx(20.0)
    assert b.metrics["driving_score"].n == 1  # one seed: the std is undefined (shown as "—")
    assert b.metrics["status_blocked"].mean == 0.5 and b.metrics["status_timed_out"].mean == 0.5


def test_duplicate_runs_across_folders_are_rejected(tmp_path):
    dirs = write_agents(tmp_path)
    with pytest.raises(ValueError, match="route 'r0' seed 0 is in both"):
        leaderboard_table([load_results(dirs[0]), load_results(dirs[0])])


def set_benchmark_version(folder, version: int | None) -> None:
    """Rewrite ``folder/results.json`` as if written by another benchmark version (None: v1)."""
    path = folder / "results.json"
    data = json.loads(path.read_text())
    if version is None:
        del data["meta"]["benchmark_version"]
    else:
        data["meta"]["benchmark_version"] = version
    path.write_text(json.dumps(data))


def test_results_of_different_benchmark_versions_are_not_ranked_together(tmp_path, monkeypatch):
    a1, a2, b = write_agents(tmp_path)
    set_benchmark_version(b, None)  # written before the field existed: version 1
    docs = [load_results(d) for d in (a1, a2, b)]
    assert [d.benchmark_version for d in docs] == [BENCHMARK_VERSION, BENCHMARK_VERSION, 1]
    message = (
        f"cannot rank results of different benchmark versions: {a1} (v{BENCHMARK_VERSION}), "
        f"{a2} (v{BENCHMARK_VERSION}), {b} (v1); "
        "re-evaluate the older runs"
    )
    with pytest.raises(ValueError) as info:
        leaderboard_table(docs)
    assert str(info.value) == message
    assert check_benchmark_versions(docs[:2]) == BENCHMARK_VERSION
    # make_report names the inputs as given (here relative to the working directory).
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError) as info:
        make_report(["A1", "B"], tmp_path / "report")
    assert str(info.value) == (
        f"cannot rank results of different benchmark versions: A1 (v{BENCHMARK_VERSION}), "
        "B (v1); re-evaluate the older runs"
    )
    assert not (tmp_path / "report").exists()
    # Benchmark v2 (the suites before LB1.0's scenarios) beside v3: refused as well.
    set_benchmark_version(b, 2)
    with pytest.raises(ValueError, match=r"\(v3\), .*\(v2\); re-evaluate the older runs"):
        leaderboard_table([load_results(d) for d in (a1, b)])
    set_benchmark_version(b, None)
    # Equal versions rank, old or new alike.
    set_benchmark_version(a1, 1)
    set_benchmark_version(a2, 1)
    rows = leaderboard_table([load_results(d) for d in (a1, a2, b)], allow_mixed=True)
    assert [(r.agent, r.benchmark_version) for r in rows] == [("A", 1), ("B", 1)]
    files = make_report([a1, a2, b], tmp_path / "report", allow_mixed=True)
    assert "Benchmark version v1." in files.markdown.read_text()


def test_make_report_writes_the_files(tmp_path):
    seen = []
    files = make_report(
        write_agents(tmp_path),
        tmp_path / "report",
        route_map_fn=lambda record, label: seen.append((record, label)),
        allow_mixed=True,
    )
    assert len(seen) == 8 and all(isinstance(r, RouteRecord) for r, _ in seen)
    assert [label for _, label in seen] == ["A"] * 6 + ["B"] * 2
    for png in (files.scores_png, files.infractions_png):
        data = png.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 5000
    md = files.markdown.read_text()
    assert f"Benchmark version v{BENCHMARK_VERSION}." in md
    assert "| Agent | Runs | DS % ↑ | RC % ↑ | IS ↑ | Coll. pedestrian /km ↓" in md
    a_line = next(line for line in md.splitlines() if line.startswith("| A |"))
    # per-seed RC = (100 + rc) / 2 = 70, 75, 80; vehicle collisions/km = mean(1/1.4, 1/1.5, 1/1.6).
    assert a_line == (
        "| A | 2 × 3 | 65.00 ± 3.00 | 75.00 ± 5.00 | 0.80 ± 0.00 | 0.00 ± 0.00 | 0.67 ± 0.04 "
        "| 0.00 ± 0.00 | 0.00 ± 0.00 | 0.00 ± 0.00 |"
    )
    # One seed: the std is undefined, not 0.
    assert "| B | 2 × 1 | 20.00 ± — | 20.00 ± — | 1.00 ± — |" in md
    assert "| B | 2 × 1 | 0.0 ± — | 0.0 ± — | 50.0 ± — | 50.0 ± — | 0.0 ± — | 0.0 ± — |" in md
    rows = list(csv.DictReader(io.StringIO(files.csv.read_text())))
    assert [r["label"] for r in rows] == ["A", "B"] and [r["agent"] for r in rows] == ["A", "B"]
    assert float(rows[0]["driving_score_mean"]) == pytest.approx(65.0)
    assert float(rows[0]["driving_score_std"]) == pytest.approx(3.0)
    assert float(rows[1]["driving_score_mean"]) == pytest.approx(20.0)
    assert rows[1]["driving_score_std"] == ""  # undefined for one seed
    assert float(rows[1]["status_timed_out_mean"]) == 0.5
    assert (rows[0]["runs"], rows[0]["n_routes"], rows[0]["n_seeds"]) == ("2 × 3", "2", "3")
    assert (rows[1]["runs"], rows[1]["n_seeds"]) == ("2 × 1", "1")


def test_terminal_table(tmp_path):
    rows = leaderboard_table([load_results(d) for d in write_agents(tmp_path)], allow_mixed=True)
    text = format_table(rows)
    lines = text.splitlines()
    assert lines[0].startswith("Agent  ") and all(c.header in lines[0] for c in PAPER_COLUMNS)
    assert "Runs" in lines[0] and set(lines[1]) == {"-"}
    assert lines[2].split()[:7] == ["A", "2", "×", "3", "65.00", "±", "3.00"]
    assert lines[3].split()[:7] == ["B", "2", "×", "1", "20.00", "±", "—"]
    assert len({len(line) for line in lines}) == 1  # fixed width


def test_plot_route_map_with_and_without_background(tmp_path):
    route = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 40.0]])
    events = [
        make_event("collisions_vehicle", 3.0, (20.0, 0.5), {"id": 1, "type": "vehicle.car"}),
        {"type": "red_light", "position": [50.0, 10.0]},
        make_event("route_dev", 9.0, (55.0, 40.0)),
    ]
    out = plot_route_map(tmp_path / "metric.png", None, None, route, events, "route 0")
    assert out.read_bytes()[:8] == PNG_MAGIC

    calls = []

    def world_to_pixel(xy: np.ndarray) -> np.ndarray:
        calls.append(xy.copy())
        return np.column_stack([xy[:, 0] * 2.0 + 10.0, 100.0 - xy[:, 1] * 2.0])

    bg = np.full((120, 140, 3), 200, np.uint8)
    out = plot_route_map(tmp_path / "img.png", bg, world_to_pixel, route, events, "route 0")
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert np.array_equal(calls[0], route)
    assert np.array_equal(calls[1], [[20.0, 0.5], [50.0, 10.0], [55.0, 40.0]])

    with pytest.raises(ValueError, match="world_to_pixel is required"):
        plot_route_map(tmp_path / "x.png", bg, None, route, events, "t")
    with pytest.raises(ValueError, match="route_xy"):
        plot_route_map(tmp_path / "x.png", None, None, route[:1], events, "t")
    with pytest.raises(ValueError, match="unknown event type"):
        plot_route_map(
            tmp_path / "x.png", None, None, route, [{"type": "x", "position": [0, 0]}], "t"
        )


def test_a_route_map_is_zoomed_to_its_route_and_events(tmp_path):
    import cv2

    # A 1000 px town whose far half is pure blue; the route lies in its first 120 px.
    bg = np.full((1000, 1000, 3), 200, np.uint8)
    bg[:, 500:] = (255, 0, 0)  # BGR blue
    route = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 40.0]])
    events = [{"type": "vehicle_blocked", "position": [50.0, 40.0]}]

    def world_to_pixel(xy: np.ndarray) -> np.ndarray:
        return np.column_stack([xy[:, 0] * 2.0 + 10.0, 100.0 - xy[:, 1] * 2.0])

    out = plot_route_map(tmp_path / "zoom.png", bg, world_to_pixel, route, events, "route 0")
    img = cv2.imread(str(out))
    blue = (img[..., 0] > 240) & (img[..., 1] < 15) & (img[..., 2] < 15)
    assert not blue.any()  # the far half of the town is not drawn
    grey = (np.abs(img.astype(int) - 200) <= 2).all(axis=-1)
    assert grey.mean() > 0.2  # the route's part of the town fills the map


def write_run(folder, agent: str, runs, *, label=None, checkpoint=None):
    """A results folder of ``agent`` with one RC-50 record per (route, seed) of ``runs``."""
    records = [rec(i, agent, seed, rid, 50.0) for i, (rid, seed) in enumerate(runs)]
    write_results(
        folder / "results.json",
        records,
        suite="mini",
        agent=agent,
        env_id="e",
        label=label,
        checkpoint=checkpoint,
    )
    return folder


def test_two_checkpoints_of_one_agent_rank_as_two_rows_and_one_label_names_one_model(tmp_path):
    runs = [("r0", 0), ("r1", 0)]
    best = CheckpointRef("run/best", "/abs/run/best", "sha256:aa")
    last = CheckpointRef("run/last", "/abs/run/last", "sha256:bb")
    a = write_run(tmp_path / "best", "pcsg", runs, checkpoint=best)
    b = write_run(tmp_path / "last", "pcsg", runs, checkpoint=last)
    docs = [load_results(a), load_results(b)]
    assert [d.label for d in docs] == ["pcsg@best", "pcsg@last"]
    assert docs[0].checkpoint == best
    rows = leaderboard_table(docs)
    assert [(r.label, r.agent) for r in rows] == [("pcsg@best", "pcsg"), ("pcsg@last", "pcsg")]
    # One label on two checkpoints would merge two models into one row: refused.
    c = write_run(
        tmp_path / "c", "pcsg", [("r0", 1), ("r1", 1)], label="pcsg@best", checkpoint=last
    )
    with pytest.raises(ValueError) as info:
        leaderboard_table([load_results(a), load_results(c)])
    assert str(info.value) == (
        f"label 'pcsg@best' names different models: {a} (agent 'pcsg', checkpoint sha256:aa) "
        f"and {c} (agent 'pcsg', checkpoint sha256:bb); evaluate them with different --label names"
    )
    # The same model's seeds, evaluated into two folders, merge into one row.
    d = write_run(tmp_path / "d", "pcsg", [("r0", 1), ("r1", 1)], checkpoint=best)
    (row,) = leaderboard_table([load_results(a), load_results(d)])
    assert (row.label, row.runs) == ("pcsg@best", "2 × 2")


def test_runs_on_other_routes_or_seeds_are_refused_unless_allowed(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_run(tmp_path / "full", "A", [("r0", 0), ("r1", 0), ("r0", 1), ("r1", 1)])
    write_run(tmp_path / "short", "B", [("r0", 0), ("r0", 1)])
    write_run(tmp_path / "seed0", "C", [("r0", 0), ("r1", 0)])
    with pytest.raises(ValueError) as info:
        make_report(["full", "short", "seed0"], tmp_path / "report")
    assert str(info.value) == (
        "cannot rank runs on different routes or seeds: 'B' (short: 1 routes × seeds [0, 1]) "
        "lacks routes r1; 'C' (seed0: 2 routes × seeds [0]) seeds [0] instead of [0, 1], "
        "compared with 'A' (full: 2 routes × seeds [0, 1]); evaluate them on the same routes "
        "and seeds, or pass --allow-mixed (allow_mixed=True) to rank them anyway"
    )
    assert not (tmp_path / "report").exists()
    files = make_report(["full", "short", "seed0"], tmp_path / "report", allow_mixed=True)
    assert {r.label: r.runs for r in files.rows} == {"A": "2 × 2", "B": "1 × 2", "C": "2 × 1"}
    md = files.markdown.read_text()
    assert "| B | 1 × 2 |" in md and "| C | 2 × 1 | 50.00 ± — |" in md
    csv_rows = {r["label"]: r for r in csv.DictReader(io.StringIO(files.csv.read_text()))}
    assert csv_rows["B"]["runs"] == "1 × 2" and csv_rows["C"]["driving_score_std"] == ""


def test_an_incomplete_grid_is_shown_and_is_not_the_same_runs(tmp_path):
    write_run(tmp_path / "a", "A", [("r0", 0), ("r1", 0), ("r0", 1), ("r1", 1)])
    write_run(tmp_path / "b", "B", [("r0", 0), ("r1", 0), ("r0", 1)])
    docs = [load_results(tmp_path / "a"), load_results(tmp_path / "b")]
    with pytest.raises(ValueError, match=r"'B' \(.*\) 3 route × seed runs instead of 4"):
        leaderboard_table(docs)
    rows = leaderboard_table(docs, allow_mixed=True)
    assert {r.label: r.runs for r in rows} == {"A": "2 × 2", "B": "2 × 2 (3 runs)"}


def test_the_report_adds_lb2_scores_when_every_row_has_them(tmp_path):
    """A's seed-0 r0 drove one quarter at 50 % of the traffic's speed: LB2.0 DS 85 there."""
    folders = write_agents(tmp_path)
    doc = json.loads((folders[0] / "results.json").read_text())
    records = [RouteRecord.from_json(r) for r in doc["_checkpoint"]["records"]]
    slow = make_event("min_speed_infractions", 30.0, (5.0, 0.0), percentage=50.0)
    records[0] = rec(0, "A", 0, "r0", 100.0, [slow])
    write_results(folders[0] / "results.json", records, suite="mini", agent="A", env_id="e")
    files = make_report(folders, tmp_path / "report", allow_mixed=True)
    md = files.markdown.read_text()
    assert "## Leaderboard 2.0 scores of the same runs" in md
    a_line = [line for line in md.splitlines() if line.startswith("| A |")][-1]
    # Per seed: LB2.0 DS (85 + 40×0.6)/2, (100 + 30)/2, (100 + 36)/2; success 50 % each (r0
    # succeeds, slow or not: Bench2Drive's success ignores min-speed infractions).
    ds = [(85 + 24) / 2, 65.0, 68.0]
    assert a_line.startswith(f"| A | 2 × 3 | {np.mean(ds):.2f} ± {np.std(ds, ddof=1):.2f} |")
    assert "| 50.0 ± 0.0 |" in a_line
    rows = list(csv.DictReader(io.StringIO(files.csv.read_text())))
    assert float(rows[0]["lb2_success_rate_mean"]) == pytest.approx(50.0)
    # A row without LB2.0 scores (an older file) drops the section for the whole report.
    b = json.loads((folders[2] / "results.json").read_text())
    for r in b["_checkpoint"]["records"]:
        del r["scores_lb2"], r["infractions_lb2"]
    (folders[2] / "results.json").write_text(json.dumps(b))
    md = make_report(folders, tmp_path / "report2", allow_mixed=True).markdown.read_text()
    assert "Leaderboard 2.0" not in md


def test_every_event_type_has_a_route_map_style():
    from pcsg_bench.core.events import EVENT_TYPES
    from pcsg_bench.leaderboard.route_maps import INFRACTION_STYLE

    assert set(INFRACTION_STYLE) == set(EVENT_TYPES)
