"""The RL observation: ``PCSGUrban-v0``'s dict as channel-first uint8 images plus one vector.

One implementation serves training (:class:`~pcsg_bench.rl.wrappers.RLWrapper`) and evaluation
(:class:`~pcsg_bench.rl.agent.SB3Agent`), so a policy sees exactly the same input in both.

Keys (each stacked ``frame_stack`` times along axis 0, oldest first):

* ``rgb``: ``uint8 (3·k, H, W)``, the front camera, channel-first;
* ``lidar_bev``: ``uint8 (2·k, H, W)``, the LiDAR pseudo-image × 255;
* ``vector``: ``float32 (12·k,)``: speed / ``speed_scale``, last steer, throttle, brake, the
  target point / ``target_scale`` (clipped), the one-hot command.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from gymnasium import spaces

from pcsg_bench.envs.road.routes import RouteOption
from pcsg_bench.envs.sensors import get_sensor_preset
from pcsg_bench.envs.urban_env import MAX_SPEED_OBS
from pcsg_bench.rl.env_config import RLEnvConfig

__all__ = ["IMAGE_KEYS", "VECTOR_SIZE", "ObservationAdapter"]

#: The image observations, in the order the features extractor reads them.
IMAGE_KEYS = ("rgb", "lidar_bev")
#: Per frame: 4 measurements, 2 target-point coordinates, the one-hot command.
VECTOR_SIZE = 4 + 2 + len(RouteOption)


class ObservationAdapter:
    """Turns successive env observations of one episode into RL observations.

    Call :meth:`reset` with the first observation of an episode (it fills the frame stack with
    copies of it, as Gymnasium's ``FrameStackObservation`` pads at the start) and :meth:`step`
    with every later one.
    """

    def __init__(self, config: RLEnvConfig) -> None:
        self.config = config
        k = config.frame_stack
        shapes: dict[str, tuple[int, ...]] = {}
        if config.sensors is not None:
            preset = get_sensor_preset(config.sensors)
            h, w, c = preset.rgb_shape
            shapes["rgb"] = (c * k, h, w)
            c, h, w = preset.lidar_bev_shape
            shapes["lidar_bev"] = (c * k, h, w)
        space = {
            key: spaces.Box(0, 255, shape=shape, dtype=np.uint8) for key, shape in shapes.items()
        }
        # Every vector entry lies within ±bound: the clipped target, the scaled speed, the rest in [-1, 1].
        bound = max(config.target_clip, MAX_SPEED_OBS / config.speed_scale, 1.0)
        space["vector"] = spaces.Box(-bound, bound, shape=(VECTOR_SIZE * k,), dtype=np.float32)
        self.observation_space = spaces.Dict(space)
        self._frames: deque[dict[str, np.ndarray]] = deque(maxlen=k)

    def reset(self, obs: dict) -> dict[str, np.ndarray]:
        """The RL observation of an episode's first env observation."""
        frame = self._frame(obs)
        self._frames.clear()
        self._frames.extend([frame] * self.config.frame_stack)
        return self._stacked()

    def step(self, obs: dict) -> dict[str, np.ndarray]:
        """The RL observation after one more env observation of the same episode."""
        if not self._frames:
            raise RuntimeError("ObservationAdapter.step before reset: call reset(first_obs)")
        self._frames.append(self._frame(obs))
        return self._stacked()

    def _frame(self, obs: dict) -> dict[str, np.ndarray]:
        cfg = self.config
        m = np.asarray(obs["measurements"], dtype=np.float32)
        command = np.zeros(len(RouteOption), dtype=np.float32)
        command[int(obs["command"])] = 1.0
        target = np.clip(
            np.asarray(obs["target_point"], dtype=np.float32) / cfg.target_scale,
            -cfg.target_clip,
            cfg.target_clip,
        )
        frame = {
            "vector": np.concatenate([[m[0] / cfg.speed_scale], m[1:4], target, command]).astype(
                np.float32
            )
        }
        if cfg.sensors is not None:
            frame["rgb"] = np.ascontiguousarray(np.moveaxis(obs["rgb"], -1, 0))
            # The BEV channels are densities in [0, 1]; rounding keeps the 256 levels exact.
            frame["lidar_bev"] = np.rint(obs["lidar_bev"] * 255.0).astype(np.uint8)
        return frame

    def _stacked(self) -> dict[str, np.ndarray]:
        if self.config.frame_stack == 1:
            return dict(self._frames[0])  # fresh arrays each step: nothing to copy
        return {key: np.concatenate([f[key] for f in self._frames]) for key in self._frames[0]}
