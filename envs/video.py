"""H.264 mp4 videos that play in a browser, encoded by the ffmpeg that ``imageio-ffmpeg`` ships.

Frames are piped raw (RGB) to an ``ffmpeg`` process that encodes them with ``libx264`` in
``yuv420p`` (the only pixel format browsers and most players decode), pads odd frame sizes to
even ones (4:2:0 chroma needs them) and moves the index to the front (``+faststart``), so a
video starts playing before it has fully downloaded.

The file is written under a temporary name beside the target (see
:func:`pcsg_bench.core.atomic.temp_path`) and renamed into place only once ffmpeg has finished
it successfully: a failed or abandoned encode never leaves a file that looks like a finished
video, and a previous video at the path stays untouched until the new one is complete.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path
from types import TracebackType
from typing import IO

import numpy as np

from pcsg_bench.core.atomic import fsync_dir, new_token, temp_path

__all__ = ["CODEC", "PIXEL_FORMAT", "VideoWriter"]

CODEC = "libx264"
"""Encoder: H.264, the codec every browser plays in an mp4."""
PIXEL_FORMAT = "yuv420p"
"""Encoded pixel format: 4:2:0 chroma, what browsers and QuickTime decode."""
PRESET = "veryfast"
"""x264 speed preset: encodes a 1600x480 debug view in ~10 ms a frame (``medium``: ~25 ms), so
writing keeps pace with the 10 Hz simulation; flat map colours compress well at any preset."""
CRF = 23
"""x264 constant rate factor (0 lossless ... 51 worst; 23 is x264's default quality)."""
STDERR_LINES = 3
"""ffmpeg messages quoted (last lines) when an encode fails."""


def _ffmpeg_exe() -> str:
    """Path of the ffmpeg binary in the ``imageio-ffmpeg`` wheel (or ``IMAGEIO_FFMPEG_EXE``)."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a core dependency
        raise OSError("writing videos needs imageio-ffmpeg: pip install imageio-ffmpeg") from exc
    return imageio_ffmpeg.get_ffmpeg_exe()


def _ffmpeg_command(exe: str, size: tuple[int, int], fps: float, out: Path) -> list[str]:
    """The ffmpeg command line: raw RGB frames of ``size`` (w, h) on stdin → H.264 mp4 ``out``."""
    w, h = size
    return [
        exe,
        *("-hide_banner", "-nostdin", "-loglevel", "error", "-y"),
        *("-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-"),
        # Pad (black, right and bottom) to even sizes: yuv420p halves both chroma dimensions.
        *("-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"),
        *("-c:v", CODEC, "-preset", PRESET, "-crf", str(CRF), "-pix_fmt", PIXEL_FORMAT),
        *("-movflags", "+faststart", "-an"),
        # The temporary name does not end in .mp4: name the container.
        *("-f", "mp4", str(out)),
    ]


def _remove(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class VideoWriter:
    """Collect RGB frames into a browser-playable H.264 mp4 file.

    Call :meth:`add` per frame and :meth:`close` to finish; :meth:`abort` (or leaving a ``with``
    block by an exception) stops the encoder and removes the partial file.

    Args:
        path: Output ``.mp4`` path (parent folders are created).
        fps: Frames per second.

    Raises:
        ValueError: The path does not end in ``.mp4`` or ``fps`` is not positive.
        OSError: The output folder cannot be created or written.
    """

    def __init__(self, path: str | os.PathLike[str], fps: float = 10.0) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"video path must end in .mp4, got {self.path}")
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        if self.path.is_dir():
            raise IsADirectoryError(21, "the video path is a folder", str(self.path))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(self.path.parent, os.W_OK):
            raise PermissionError(13, "cannot write a video in this folder", str(self.path.parent))
        self.fps = float(fps)
        self._tmp = temp_path(self.path, new_token())
        self._proc: subprocess.Popen | None = None
        self._stderr: IO[bytes] | None = None
        self._shape: tuple[int, int] | None = None
        self.frames = 0

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def add(self, frame_rgb: np.ndarray) -> None:
        """Append one RGB uint8 frame (all frames must have the first frame's size).

        Raises:
            ValueError: Not an (H, W, 3) uint8 image, or another size than the first frame.
            OSError: ffmpeg cannot be started or stopped encoding (the partial file is removed).
        """
        frame = np.asarray(frame_rgb)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(
                f"video frames must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}"
            )
        h, w = frame.shape[:2]
        if self._proc is None:
            if self._shape is not None:
                raise ValueError(f"the video {self.path} is already closed")
            self._start((w, h))
        elif (h, w) != self._shape:
            raise ValueError(
                f"frame size {(w, h)} differs from the first frame's {self._shape[::-1]}"
            )
        assert self._proc is not None and self._proc.stdin is not None
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame).tobytes())
        except (BrokenPipeError, OSError):
            raise self._failure("stopped encoding") from None
        self.frames += 1

    def _start(self, size: tuple[int, int]) -> None:
        """Start ffmpeg for frames of ``size`` (w, h); its messages go to a temporary file."""
        self._shape = (size[1], size[0])
        # A file, not a pipe: a pipe nobody reads while frames are written could fill and block.
        self._stderr = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(
                _ffmpeg_command(_ffmpeg_exe(), size, self.fps, self._tmp),
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self._stderr,
            )
        except OSError as exc:
            self._stderr.close()
            raise OSError(f"could not start ffmpeg for {self.path}: {exc}") from exc

    def close(self) -> Path:
        """Finish the file and move it into place; returns its path.

        Raises:
            ValueError: No frames were added.
            OSError: ffmpeg failed (nothing is left at the path; a previous file stays).
        """
        if self._proc is None:
            raise ValueError(f"no frames were added to the video {self.path}")
        proc = self._proc
        try:
            assert proc.stdin is not None
            proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass  # ffmpeg already exited; its status below says why
        if proc.wait() != 0:
            raise self._failure(f"exited with status {proc.returncode}")
        self._finish()
        _fsync_file(self._tmp)  # ffmpeg does not: the rename must not outlive the content
        os.replace(self._tmp, self.path)
        fsync_dir(self.path.parent)
        return self.path

    def abort(self) -> None:
        """Stop encoding and remove the partial file (nothing is written at the path)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
        self._finish()
        _remove(self._tmp)

    def _failure(self, what: str) -> OSError:
        """Stop ffmpeg, remove the partial file; the error to raise, quoting ffmpeg."""
        message = ""
        if self._stderr is not None:
            self._stderr.seek(0)
            lines = self._stderr.read().decode(errors="replace").strip().splitlines()
            message = "; ".join(lines[-STDERR_LINES:])
        self.abort()
        return OSError(
            f"ffmpeg {what} while writing {self.path}" + (f": {message}" if message else "")
        )

    def _finish(self) -> None:
        self._proc = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __del__(self) -> None:
        # A writer dropped without close() (e.g. an episode that raised): no orphan ffmpeg and no
        # partial file left behind.
        if getattr(self, "_proc", None) is not None:
            try:
                self.abort()
            except Exception:  # pragma: no cover - e.g. at interpreter shutdown
                pass
