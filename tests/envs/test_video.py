"""The mp4 writer: browser-playable H.264 (yuv420p, even sizes, faststart), written atomically."""

from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from pcsg_bench.envs import video
from pcsg_bench.envs.video import VideoWriter


def _frames(n: int, h: int, w: int) -> list[np.ndarray]:
    """Frames of flat colours (exact after lossy coding, within a few levels)."""
    out = []
    for k in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, : w // 2] = (200, 40, 40)
        f[:, w // 2 :] = (40, 40 + 20 * k, 200)
        out.append(f)
    return out


def probe(path: Path) -> tuple[dict, list[np.ndarray]]:
    """The stream metadata ffmpeg reports and the decoded RGB frames of a video."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in reader]
    return meta, frames


def test_video_is_h264_yuv420p_with_every_frame(tmp_path):
    frames = _frames(7, 63, 101)  # odd sizes: padded to even ones
    writer = VideoWriter(tmp_path / "v.mp4", fps=10)
    for f in frames:
        writer.add(f)
    assert writer.close() == tmp_path / "v.mp4"
    meta, decoded = probe(tmp_path / "v.mp4")
    assert meta["codec"] == "h264"
    assert meta["pix_fmt"].split("(")[0] == "yuv420p"
    assert meta["size"] == (102, 64) and meta["fps"] == 10
    assert len(decoded) == 7
    for f, d in zip(frames, decoded, strict=True):
        # The picture is kept (top-left aligned), the padding column and row are black (but for
        # the colour that 4:2:0 chroma spreads over 2x2 pixels).
        inner = d[:63, :101].astype(int)
        assert np.abs(inner[8:-8, 8:42] - f[8:-8, 8:42]).max() < 12
        assert np.abs(inner[8:-8, 60:92] - f[8:-8, 60:92]).max() < 12
        assert d[:, 101].mean() < 40 and d[63].mean() < 40
    data = (tmp_path / "v.mp4").read_bytes()
    assert data.index(b"moov") < data.index(b"mdat")  # +faststart: the index comes first
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]  # no temporary left


def test_previous_file_stays_until_the_new_video_is_complete(tmp_path):
    path = tmp_path / "v.mp4"
    path.write_bytes(b"old")
    with VideoWriter(path, fps=5) as writer:
        for f in _frames(3, 32, 32):
            writer.add(f)
        assert path.read_bytes() == b"old"  # being encoded under a temporary name
    assert probe(path)[0]["codec"] == "h264"


def test_an_exception_aborts_and_leaves_nothing(tmp_path):
    path = tmp_path / "v.mp4"
    path.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="episode"), VideoWriter(path) as writer:
        writer.add(_frames(1, 32, 32)[0])
        raise RuntimeError("the episode failed")
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_a_failed_encode_is_one_line_and_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setattr(video, "CODEC", "no-such-encoder")
    writer = VideoWriter(tmp_path / "v.mp4")
    with pytest.raises(OSError, match="ffmpeg") as exc:
        for f in _frames(3, 32, 32):
            writer.add(f)
        writer.close()
    message = str(exc.value)
    assert "\n" not in message and "encoder" in message.lower()  # ffmpeg's own reason is quoted
    assert list(tmp_path.iterdir()) == []


def test_bad_paths_and_frames_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=r"\.mp4"):
        VideoWriter(tmp_path / "v.avi")
    with pytest.raises(ValueError, match="fps"):
        VideoWriter(tmp_path / "v.mp4", fps=0)
    (tmp_path / "dir.mp4").mkdir()
    with pytest.raises(IsADirectoryError, match="folder"):
        VideoWriter(tmp_path / "dir.mp4")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(OSError):
        VideoWriter(tmp_path / "afile" / "v.mp4")
    writer = VideoWriter(tmp_path / "v.mp4")
    with pytest.raises(ValueError, match="no frames"):
        writer.close()
    with pytest.raises(ValueError, match="uint8"):
        writer.add(np.zeros((8, 8, 3), np.float32))
    writer.add(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="differs"):
        writer.add(np.zeros((8, 10, 3), np.uint8))
    writer.close()
    with pytest.raises(ValueError, match="closed"):
        writer.add(np.zeros((8, 8, 3), np.uint8))
