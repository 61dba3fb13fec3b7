"""Driving agents that run a trained checkpoint (P-CSG, LateFusion, the TransFuser family) in
closed loop.

Each step the network predicts T waypoints from the observation (batch 1, eval mode, no
gradients) and the TransFuser 2021 PID controller (:class:`WaypointController`, ``docs/agents.md``
§Controller) turns them into ``[steer, throttle, brake]``. The agent declares the sensor preset
its checkpoint was trained with (``sensors``), so the evaluator builds the env with matching
camera and LiDAR sizes; the observation keys it reads are ``rgb``, ``lidar_bev``,
``measurements`` and ``target_point`` (``docs/contracts.md`` §Observation).

``make_agent("pcsg", checkpoint="RUN/best")`` builds :class:`PCSGAgent`; ``"late_fusion"``,
``"transfuser"``, ``"geometric_fusion"`` and ``"transfuser_plus"`` build their agents likewise.
:class:`CheckpointAgent` accepts any kind.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from pcsg_bench.agents.base import Agent
from pcsg_bench.agents.checkpoint import CONFIG_FILE, load_checkpoint, read_checkpoint_config
from pcsg_bench.agents.controller import ControllerConfig, WaypointController
from pcsg_bench.agents.creep import CreepConfig, CreepRule
from pcsg_bench.envs.sensors import get_sensor_preset

__all__ = [
    "CheckpointAgent",
    "GeometricFusionAgent",
    "LateFusionAgent",
    "PCSGAgent",
    "PrivilegedStudentAgent",
    "TransFuserAgent",
    "TransFuserPlusAgent",
]

#: Observation keys the networks read.
MODEL_INPUTS = ("rgb", "lidar_bev", "measurements", "target_point")


class CheckpointAgent(Agent):
    """Drives the waypoints a trained network predicts (any checkpoint kind).

    Args:
        checkpoint: Checkpoint directory (``config.json`` + ``model.pt``), e.g. ``RUN/best``.
        device: Torch device for the network ("cpu", "cuda", ...).
        threads: torch intra-op threads for the network's forward pass, set around each
            call and restored afterwards; None = the process setting. Default 1: batch-1
            inference of the small preset takes ≈ 7–9 ms on one thread of the 2-core reference
            VM but ≈ 55 ms with two threads (OpenMP overhead at batch 1).
        controller: PID constants (TransFuser 2021 defaults).
        creep: Drive on slowly after standing long with nothing ahead
            (:mod:`pcsg_bench.agents.creep`); None (default) = never.

    Attributes:
        model: The network, in eval mode.
        model_config: Its config (``PCSGConfig`` / ``LateFusionConfig``).
        metadata: The checkpoint's metadata (epoch, metrics, ...).
        kind: The checkpoint's model kind ("pcsg", "late_fusion", "interfuser", ...).
        last_waypoints: (T, 2) waypoints predicted at the last step [m], ego frame.
        last_brake_prob: The brake head's probability at the last step (None without one).
        creep: The route's :class:`~pcsg_bench.agents.creep.CreepRule`, or None.

    Raises:
        FileNotFoundError: The checkpoint directory or one of its files is missing (path named).
        ValueError: A corrupt checkpoint, or one of another kind than the class expects.
    """

    #: The checkpoint kind this class drives; None = any.
    expected_kind: ClassVar[str | None] = None

    def __init__(
        self,
        checkpoint: str | os.PathLike,
        device: str = "cpu",
        threads: int | None = 1,
        controller: ControllerConfig | None = None,
        creep: CreepConfig | None = None,
    ) -> None:
        path = Path(checkpoint)
        if not (path / CONFIG_FILE).is_file() and (path / "best" / CONFIG_FILE).is_file():
            raise FileNotFoundError(
                f"{path} is a training run directory, not a checkpoint: pass {path / 'best'} "
                f"(or {path / 'last'})"
            )
        kind, _, _ = read_checkpoint_config(path)  # cheap check before loading the weights
        if kind == PrivilegedStudentAgent.expected_kind and not self.privileged:
            raise ValueError(
                f"checkpoint {path} holds a privileged student, which reads the env's labels: "
                "drive it with the 'privileged' agent"
            )
        if self.expected_kind is not None and kind != self.expected_kind:
            raise ValueError(
                f"checkpoint {path} holds a {kind!r} model, but {type(self).__name__} drives "
                f"{self.expected_kind!r} checkpoints; use the {kind!r} agent"
            )
        if threads is not None and (
            isinstance(threads, bool) or int(threads) != threads or threads < 1
        ):
            raise ValueError(f"threads must be None or an integer >= 1, got {threads!r}")
        self.threads = None if threads is None else int(threads)
        self.kind = kind
        self.checkpoint = path
        self.device = torch.device(device)
        self.model, self.model_config, self.metadata = load_checkpoint(path, self.device)
        self.model.eval()
        preset = get_sensor_preset(self.model_config.sensor_preset)
        self.sensors = preset.name
        self.name = kind
        self._shapes = {
            "rgb": preset.rgb_shape,
            "lidar_bev": preset.lidar_bev_shape,
            "measurements": (4,),
            "target_point": (2,),
        }
        self.controller = WaypointController(controller)
        self.last_waypoints: np.ndarray | None = None
        self.last_brake_prob: float | None = None
        self.creep = None if creep is None else CreepRule(creep, preset.bev_px_per_m)

    def reset(self, route_info: dict) -> None:
        """Start a route: clear the PID histories (and the creeping state)."""
        self.controller.reset()
        self.last_waypoints = None
        self.last_brake_prob = None
        if self.creep is not None:
            self.creep.reset()

    def _batch(self, obs: dict) -> dict[str, torch.Tensor]:
        missing = [k for k in MODEL_INPUTS if k not in obs]
        if missing:
            raise KeyError(
                f"{type(self).__name__} needs observation keys {missing} (build the env with "
                f"sensors={self.sensors!r}); the observation has {sorted(obs)}"
            )
        batch = {}
        for key in MODEL_INPUTS:
            arr = np.asarray(obs[key])
            if arr.shape != self._shapes[key]:
                raise ValueError(
                    f"observation {key!r} has shape {arr.shape}, the {self.sensors!r} preset of "
                    f"checkpoint {self.checkpoint} needs {self._shapes[key]}"
                )
            if key == "rgb" and arr.dtype != np.uint8:
                raise ValueError(f"observation 'rgb' must be uint8, got {arr.dtype}")
            dtype = np.uint8 if key == "rgb" else np.float32
            batch[key] = torch.from_numpy(np.ascontiguousarray(arr, dtype=dtype))[None]
        return batch

    def outputs(self, obs: dict, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """The network's outputs for ``obs`` (batch dimension removed, float64 numpy).

        One forward pass at batch 1, no gradients, on ``threads`` torch threads.

        Args:
            obs: One observation.
            keys: The outputs to return (converting a large one, e.g. a segmentation, costs
                time); None = all.
        """
        batch = self._batch(obs)
        previous = torch.get_num_threads()
        switch = self.threads is not None and self.threads != previous
        if switch:
            torch.set_num_threads(self.threads)
        try:
            with torch.no_grad():
                out = self.model(batch)
        finally:
            if switch:
                torch.set_num_threads(previous)
        return {
            k: v[0].detach().cpu().numpy().astype(np.float64)
            for k, v in out.items()
            if keys is None or k in keys
        }

    def predict(self, obs: dict) -> np.ndarray:
        """The (T, 2) waypoints [m] (ego frame) the network predicts for ``obs``."""
        return self.outputs(obs, ("waypoints",))["waypoints"]

    def act(self, obs: dict) -> np.ndarray:
        """Predict waypoints and drive them: float32 ``[steer, throttle, brake]``.

        A model with a brake head brakes (desired speed 0) where its probability exceeds the
        model config's ``brake_threshold``, whatever the waypoints and the creeping rule say.
        """
        out = self.outputs(obs, ("waypoints", "brake"))
        waypoints = out["waypoints"]
        self.last_waypoints = waypoints
        speed = float(np.asarray(obs["measurements"], dtype=np.float64)[0])
        floor = None if self.creep is None else self.creep.step(speed, obs["lidar_bev"])
        if floor is not None:
            waypoints = self.creep.path(waypoints)
        cap = None
        if "brake" in out:
            self.last_brake_prob = float(1.0 / (1.0 + np.exp(-float(out["brake"]))))
            if self.last_brake_prob > self.model_config.brake_threshold:
                cap = 0.0
        return self.controller.control(waypoints, speed, target_speed=cap, min_speed=floor)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.checkpoint)!r}, sensors={self.sensors!r})"


class PCSGAgent(CheckpointAgent):
    """Drives a P-CSG checkpoint (``pcsg-bench evaluate --agent pcsg --checkpoint RUN/best``)."""

    expected_kind: ClassVar[str | None] = "pcsg"


class LateFusionAgent(CheckpointAgent):
    """Drives a LateFusion checkpoint (``--agent late_fusion --checkpoint RUN/best``)."""

    expected_kind: ClassVar[str | None] = "late_fusion"


class TransFuserAgent(CheckpointAgent):
    """Drives a TransFuser checkpoint (``--agent transfuser --checkpoint RUN/best``)."""

    expected_kind: ClassVar[str | None] = "transfuser"


class GeometricFusionAgent(CheckpointAgent):
    """Drives a Geometric Fusion checkpoint (``--agent geometric_fusion --checkpoint RUN/best``)."""

    expected_kind: ClassVar[str | None] = "geometric_fusion"


class TransFuserPlusAgent(CheckpointAgent):
    """Drives a TransFuser+ checkpoint (``--agent transfuser_plus --checkpoint RUN/best``)."""

    expected_kind: ClassVar[str | None] = "transfuser_plus"


class PrivilegedStudentAgent(CheckpointAgent):
    """Drives a privileged student (``--agent privileged --checkpoint RUN/best``).

    Privileged: each step its raster's inputs (``seg_topdown``, ``traffic_light``,
    ``stop_sign``, ``stop_line``: :data:`~pcsg_bench.agents.privileged.RASTER_INPUTS`) are the
    env's labels of the current state (``PCSGUrbanEnv.labels``), as the dataset recorded them.
    """

    expected_kind: ClassVar[str | None] = "privileged"
    privileged = True

    def bind(self, env: Any) -> None:
        self.env = env

    def _batch(self, obs: dict) -> dict[str, torch.Tensor]:
        from pcsg_bench.agents.privileged import RASTER_INPUTS

        batch = super()._batch(obs)
        labels = self.env.labels()
        for key in RASTER_INPUTS:
            batch[key] = torch.from_numpy(np.ascontiguousarray(labels[key]))[None]
        return batch
