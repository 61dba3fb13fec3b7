"""CLI smoke tests: one per command, plus bad input."""

import cv2
import pytest

from pcsg_bench.cli import main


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
        main(["drive", "--suite", "smoke", "--route", "smoke/stop-right", "--video", str(video)])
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
