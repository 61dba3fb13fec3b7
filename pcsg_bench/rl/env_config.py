"""How a ``PCSGUrban-v0`` observation and action look to an RL algorithm (:class:`RLEnvConfig`).

The benchmark's observation is made for imitation agents: ``rgb`` is channel-last, ``lidar_bev``
is float32 in [0, 1], the measurements are raw units and the command is an integer. SB3 would
flatten the float LiDAR image into a 33,036-wide MLP input. The RL view turns the images into
channel-first ``uint8`` images (so SB3 treats them as images, normalises them by 255 and a CNN
reads them) and everything else into one scaled vector. The config is stored with every trained
model, so evaluation rebuilds exactly the view the policy was trained on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pcsg_bench.agents.config_dict import DictConfig

__all__ = ["ACTION_MODES", "RLEnvConfig"]

#: ``RLEnvConfig.action``: "accel" = [steer, acceleration] in [-1, 1]², "raw" = the env's own
#: [steer, throttle, brake].
ACTION_MODES = ("accel", "raw")


@dataclass(frozen=True)
class RLEnvConfig(DictConfig):
    """The RL view of ``PCSGUrban-v0`` (:class:`pcsg_bench.rl.wrappers.RLWrapper`).

    Attributes:
        sensors: Sensor preset ("small", "paper") whose images the policy sees; None = the
            measurement vector only.
        frame_stack: Number of consecutive frames stacked along the channel axis (images and
            vector) [frames].
        action: "accel": a 2-D action [steer, a] with a > 0 throttle and a < 0 brake, so the policy
            cannot press both (the usual choice for CARLA RL, e.g. Roach); "raw": the env's
            [steer, throttle, brake].
        stall_timeout: Training only: end an episode after this long without route progress,
            as the env's 180 s blocked rule would (truncated, with the ``route_failure`` reward),
            so a stuck policy does not fill the rollout buffer with standing still [s]; 0 = off.
            Evaluation never uses it.
        min_progress: Route progress that counts as moving for ``stall_timeout`` [m].
        speed_scale: The speed measurement is divided by this [m/s].
        target_scale: The target point is divided by this and clipped to ±``target_clip`` [m].
        target_clip: Bound of the scaled target point [-].
    """

    sensors: str | None = "small"
    frame_stack: int = 1
    action: str = "accel"
    stall_timeout: float = 20.0
    min_progress: float = 0.5
    speed_scale: float = 10.0
    target_scale: float = 50.0
    target_clip: float = 4.0

    def __post_init__(self) -> None:
        if self.sensors is not None:
            from pcsg_bench.envs.sensors import get_sensor_preset

            get_sensor_preset(self.sensors)  # raises with the valid names
        v = self.frame_stack
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"RLEnvConfig.frame_stack must be an integer >= 1, got {v!r}")
        if self.action not in ACTION_MODES:
            raise ValueError(
                f"RLEnvConfig.action must be one of {ACTION_MODES}, got {self.action!r}"
            )
        for name in ("stall_timeout", "min_progress"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"RLEnvConfig.{name} must be finite and >= 0, got {value}")
        for name in ("speed_scale", "target_scale", "target_clip"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"RLEnvConfig.{name} must be finite and > 0, got {value}")
