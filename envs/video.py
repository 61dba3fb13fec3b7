"""MP4 videos with OpenCV (``mp4v``), written to a temporary file and renamed when complete."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

__all__ = ["VideoWriter"]


class VideoWriter:
    """Collect RGB frames into an mp4 file.

    Args:
        path: Output ``.mp4`` path (parent folders are created).
        fps: Frames per second.
    """

    def __init__(self, path: str | os.PathLike[str], fps: float = 10.0) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"video path must end in .mp4, got {self.path}")
        if fps <= 0:
            raise ValueError("fps must be positive")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = float(fps)
        self._tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp.mp4")
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def add(self, frame_rgb: np.ndarray) -> None:
        """Append one RGB uint8 frame (all frames must have the first frame's size)."""
        frame = np.asarray(frame_rgb)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(
                f"video frames must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}"
            )
        h, w = frame.shape[:2]
        if self._writer is None:
            self._size = (w, h)
            self._writer = cv2.VideoWriter(
                str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h)
            )
            if not self._writer.isOpened():
                raise OSError(f"OpenCV could not open a video writer for {self._tmp}")
        elif (w, h) != self._size:
            raise ValueError(f"frame size {(w, h)} differs from the first frame's {self._size}")
        self._writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file and move it into place; returns its path."""
        if self._writer is None:
            raise ValueError("no frames were added to the video")
        self._writer.release()
        self._writer = None
        os.replace(self._tmp, self.path)
        return self.path
