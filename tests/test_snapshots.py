"""The library behind ``pcsg-bench render``: a playable mp4 and the PNGs of one frame."""

import json

import cv2
import numpy as np
import pytest

from pcsg_bench.envs.sensors.suite import SEG_COLORS
from pcsg_bench.snapshots import render_route_frame, render_route_video
from tests.envs.test_video import probe


def test_video_is_h264_with_one_frame_per_step(tmp_path):
    path = render_route_video(
        "smoke", "smoke/signal-left", tmp_path / "run.mp4", seed=0, sensors="small", max_steps=12
    )
    assert path == tmp_path / "run.mp4" and path.exists()
    meta, frames = probe(path)
    assert meta["codec"] == "h264" and meta["pix_fmt"].split("(")[0] == "yuv420p"
    assert meta["size"] == (1600, 480)
    assert len(frames) == 13  # the reset frame and one per step
    assert frames[0].mean() > 20  # real pictures, not black frames
    # OpenCV decodes it too (the CLI tests count frames with it).
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 13
    cap.release()


def test_a_failed_episode_leaves_no_video(tmp_path):
    (tmp_path / "run.mp4").write_bytes(b"old")
    with pytest.raises(ValueError, match="agent failed"):
        render_route_video(
            "smoke",
            0,
            tmp_path / "run.mp4",
            sensors="small",
            agent_name="tests.leaderboard.crashing_agent:CrashingAgent",
        )
    # The partial video is removed; the previous file at the path is kept.
    assert [p.name for p in tmp_path.iterdir()] == ["run.mp4"]
    assert (tmp_path / "run.mp4").read_bytes() == b"old"


def test_frame_writes_camera_bev_and_both_segmentations(tmp_path):
    paths = render_route_frame(
        "smoke", "smoke/signal-left", 6, tmp_path / "f", seed=0, sensors="small"
    )
    assert set(paths) == {"camera", "lidar_bev", "seg_front", "seg_topdown", "debug", "labels"}
    shapes = {
        "camera": (96, 128, 3),
        "lidar_bev": (128, 128, 3),
        "seg_front": (96, 128, 3),
        "seg_topdown": (128, 128, 3),
        "debug": (480, 1600, 3),
    }
    for name, shape in shapes.items():
        img = cv2.imread(str(paths[name]))
        assert img is not None and img.shape == shape, name
    seg = cv2.imread(str(paths["seg_front"]))[..., ::-1].reshape(-1, 3)
    # Only the four class colours appear.
    assert {tuple(c) for c in np.unique(seg, axis=0)} <= {tuple(c) for c in SEG_COLORS}
    info = json.loads(paths["labels"].read_text())
    assert info["frame"] == 6 and info["route"] == "smoke/signal-left"
    assert info["traffic_light"] in (0, 1, 2, 3) and info["stop_sign"] in (0, 1)


def test_bad_arguments_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="frame_k"):
        render_route_frame("smoke", 0, -1, tmp_path)
    with pytest.raises(ValueError, match=r"\.mp4"):
        render_route_video("smoke", 0, tmp_path / "run.avi", max_steps=2)
    with pytest.raises(ValueError, match="max_steps"):
        render_route_video("smoke", 0, tmp_path / "run.mp4", max_steps=0)
    with pytest.raises(ValueError, match="agent"):
        render_route_video("smoke", 0, tmp_path / "run.mp4", agent_name="nobody", max_steps=2)
