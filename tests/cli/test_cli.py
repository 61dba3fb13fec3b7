"""CLI smoke tests: one per command, plus bad input."""

import json

import cv2
import pytest

from pcsg_bench.cli import main
from tests.envs.test_video import probe


def test_help_has_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["drive", "--help"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_routes_list(capsys):
    assert main(["routes", "list"]) == 0
    out = capsys.readouterr().out
    assert "training" in out and "smoke" in out
    assert main(["routes", "list", "--suite", "smoke"]) == 0
    assert "smoke/signal-left" in capsys.readouterr().out


def test_drive_writes_a_video(tmp_path, capsys):
    video = tmp_path / "run.mp4"
    assert (
        main(
            [
                "drive",
                *("--suite", "smoke", "--route", "smoke/stop-right", "--agent", "expert"),
                *("--video", str(video)),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "smoke/stop-right" in out and "Completed" in out
    cap = cv2.VideoCapture(str(video))
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) > 100 and cap.get(cv2.CAP_PROP_FRAME_WIDTH) == 480


def test_bad_input_is_one_line_and_status_2(capsys):
    assert main(["drive", "--agent", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown agent 'nope'" in err and "route_follower" in err
    assert main(["routes", "list", "--suite", "nope"]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["drive", "--episodes", "0"])
    assert exc.value.code == 2


def test_routes_show_writes_a_map(tmp_path, capsys):
    out = tmp_path / "route.png"
    assert main(["routes", "show", "town05-long-like/00", "--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 100
    assert "Scenario3 x" in capsys.readouterr().out


def test_routes_list_json_lists_every_scenario_with_its_class(capsys):
    assert main(["routes", "list", "--suite", "town05-short-like", "--limit", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["suite"] == "town05-short-like" and doc["routes_listed"] == 2
    first = doc["route_list"][0]["scenarios"][0]
    assert {"name", "class", "subtype", "route_m"} <= set(first)
    assert set(doc["per_class"]) <= {
        "ControlLoss",
        "DynamicObjectCrossing",
        "VehicleTurningRoute",
        "SignalJunctionCrossingRoute",
        "NoSignalJunctionCrossingRoute",
    }
    assert sum(doc["per_class"].values()) == doc["scenarios"] > 0
    assert main(["routes", "list", "--json"]) == 2  # one suite at a time


def test_suite_generate_then_list_and_show(tmp_path, capsys):
    suite = tmp_path / "heldout.json"
    args = ["suite", "generate", "--town-seed", "9", "--routes", "2", "--length", "150-300"]
    assert main([*args, "--out", str(suite), "--name", "heldout"]) == 0
    out = capsys.readouterr().out
    assert "town gen-9" in out and "junctions" in out and "heldout/01" in out
    assert main(["routes", "list", "--suite", str(suite)]) == 0
    out = capsys.readouterr().out
    assert "heldout/00" in out and "gen-9" in out
    png = tmp_path / "route.png"
    assert main(["routes", "show", "--suite", str(suite), "heldout/01", "--out", str(png)]) == 0
    assert "heldout/01" in capsys.readouterr().out and cv2.imread(str(png)) is not None
    # An existing file is kept unless --force.
    assert main([*args, "--out", str(suite)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main([*args, "--out", str(suite), "--name", "heldout", "--force"]) == 0
    capsys.readouterr()


def test_suite_generate_bad_input(tmp_path, capsys):
    base = ["suite", "generate", "--town-seed", "9", "--routes", "2"]
    assert main([*base, "--length", "900-100", "--out", str(tmp_path / "a.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "shortest < longest" in err
    assert main([*base, "--length", "100-900", "--out", str(tmp_path / "no" / "a.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    for bad in (["--routes", "0", "--length", "100-900"], ["--routes", "1", "--length", "100"]):
        with pytest.raises(SystemExit) as exc:
            main(["suite", "generate", "--town-seed", "9", *bad, "--out", "a.json"])
        assert exc.value.code == 2
    assert not list(tmp_path.iterdir())


def test_evaluate_and_leaderboard(tmp_path, capsys):
    for agent in ("expert", "no-rules"):
        assert (
            main(
                [
                    "evaluate",
                    "--routes",
                    "smoke",
                    "--agent",
                    agent,
                    "--out",
                    str(tmp_path / agent),
                    "--quiet",
                ]
            )
            == 0
        )
    out = capsys.readouterr().out
    assert "DS" in out and "expert" in out
    assert (
        main(
            [
                "leaderboard",
                str(tmp_path / "expert"),
                str(tmp_path / "no-rules"),
                "--out",
                str(tmp_path / "report"),
                "--maps",
            ]
        )
        == 0
    )
    assert (tmp_path / "report" / "leaderboard.md").read_text().count("expert") >= 1
    assert (tmp_path / "report" / "scores.png").exists()
    assert len(list((tmp_path / "report" / "maps").glob("*.png"))) == 4


def test_collect_dataset_info_train_and_evaluate_a_checkpoint(tmp_path, capsys):
    data, run = tmp_path / "data", tmp_path / "run"
    assert (
        main(
            [
                "collect",
                "--suite",
                "smoke",
                "--episodes",
                "1",
                "--out",
                str(data),
                "--sensors",
                "small",
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["dataset", "info", str(data)]) == 0
    assert "frames" in capsys.readouterr().out
    assert (
        main(
            [
                "train",
                "--agent",
                "pcsg",
                "--data",
                str(data),
                "--preset",
                "small",
                "--epochs",
                "1",
                "--batch-size",
                "8",
                "--out",
                str(run),
                "--val-towns",
                "--no-progress",
                "--eval-every",
                "1",
                "--eval-routes",
                "1",
                "--best-metric",
                "driving_score",
            ]
        )
        == 0
    )
    assert (run / "best" / "config.json").exists()
    # The closed-loop evaluation of the epoch is an evaluation of route smoke/signal-left, seed 0
    # (pcsg-bench evaluate's own: tests/cli/test_baselines.py and test_evaluate_and_leaderboard
    # drive checkpoints through the evaluate command), and its score is the one logged.
    assert [p.name for p in (run / "eval").iterdir()] == ["epoch-0001"]  # no temporary left
    evaluated = json.loads((run / "eval" / "epoch-0001" / "results.json").read_text())
    records = evaluated["_checkpoint"]["records"]
    assert [(r["route_id"], r["seed"]) for r in records] == [("smoke/signal-left", 0)]
    logged = json.loads((run / "metrics.jsonl").read_text())["eval_driving_score"]
    assert logged == evaluated["_checkpoint"]["global_record"]["scores"]["score_composed"]
    assert (
        main(["train", "--agent", "pcsg", "--data", str(tmp_path / "missing"), "--out", str(run)])
        == 2
    )


def test_render_video_and_frames(tmp_path):
    video = tmp_path / "run.mp4"
    assert (
        main(
            [
                "render",
                "--route",
                "smoke/stop-right",
                "--out",
                str(video),
                "--max-steps",
                "30",
                "--sensors",
                "small",
            ]
        )
        == 0
    )
    cap = cv2.VideoCapture(str(video))
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) == 31
    assert probe(video)[0]["codec"] == "h264"  # plays in a browser
    frames = tmp_path / "frames"
    assert (
        main(
            [
                "render",
                "--route",
                "smoke/stop-right",
                "--frame",
                "5",
                "--out",
                str(frames),
                "--sensors",
                "small",
            ]
        )
        == 0
    )
    assert {p.name for p in frames.iterdir()} >= {
        "camera.png",
        "lidar_bev.png",
        "seg_front.png",
        "seg_topdown.png",
    }
    assert main(["render", "--route", "smoke/stop-right", "--out", str(tmp_path / "x.avi")]) == 2
