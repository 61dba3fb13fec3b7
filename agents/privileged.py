"""The privileged student: the learned agents' waypoint head on a privileged bird's-eye raster.

Roach (Zhang et al., ICCV 2021) and PlanT (Renz et al., CoRL 2022) drive from privileged inputs
instead of camera and LiDAR: what perception would have to recover, given exactly. Here the
raster is built from labels every dataset already records (``docs/contracts.md`` §Labels), so
the student trains on any dataset ``pcsg-bench collect`` wrote, with no new collection:

* channels 0–3: ``seg_topdown`` one-hot (0 lanes and junction areas, 1 sidewalks and verges,
  2 vehicles, cyclists, pedestrians and obstacles, 3 buildings, poles, markings and stop
  lines) — the same 32 m × 32 m ego-frame window as ``lidar_bev``;
* channel 4: the next stop line while its light is red or yellow (``stop_line`` where
  ``traffic_light`` ∈ {0, 1});
* channel 5: the next stop line while its stop sign is still to be served (``stop_sign`` = 1).

A ResNet (LateFusion's LiDAR branch, 6 input planes) encodes the raster, the ego speed is
embedded and added (``measurements = "speed"``; the last controls are never read), and the
:class:`~pcsg_bench.agents.pcsg.model.WaypointGRU` with the target point predicts the 4 waypoints
that the controller drives, exactly as for P-CSG and LateFusion. It is the ceiling of the
imitation recipe without perception, and a diagnostic: if it cannot drive, the fault is the
labels, the data or the controller, not the camera and LiDAR encoders.

It is a privileged agent (``pcsg-bench evaluate --agent privileged --checkpoint RUN/best``):
while driving, its raster comes from the env's labels of the current state
(:class:`PrivilegedStudentAgent`): like the expert's, its scores are a diagnostic, not an entry
beside the sensor-only agents.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from torch import nn

from pcsg_bench.agents.backbones import ResNet
from pcsg_bench.agents.model_config import BASE_LABELS, ModelConfig
from pcsg_bench.agents.pcsg.config import GRU_INPUTS, WAYPOINT_L1_REDUCTIONS
from pcsg_bench.agents.pcsg.model import WaypointGRU, mlp
from pcsg_bench.agents.pcsg.penalties import PenaltyConfig

__all__ = [
    "RASTER_CHANNELS",
    "RASTER_INPUTS",
    "PrivilegedConfig",
    "PrivilegedStudent",
    "privileged_raster",
]

#: Planes of the raster (module docstring).
RASTER_CHANNELS = 6
#: Classes of ``seg_topdown`` (one plane each).
SEG_CLASSES = 4
#: The labels the raster is drawn from (beside ``measurements`` and ``target_point``).
RASTER_INPUTS = ("seg_topdown", "traffic_light", "stop_sign", "stop_line")
#: ``traffic_light`` values that make the stop line a hazard (0 red, 1 yellow).
HAZARD_LIGHTS = (0, 1)
#: Measurement inputs: the ego speed, or nothing.
MEASUREMENT_INPUTS = ("speed", "none")


@dataclass(frozen=True)
class PrivilegedConfig(ModelConfig):
    """Privileged student architecture and loss.

    Attributes:
        sensor_preset: Sensor preset name (gives the raster's grid: ``lidar_bev``'s).
        depth: ResNet depth of the raster encoder (18 or 34) [-].
        width: Width multiplier of the ResNet [-].
        join_hidden: Hidden sizes of the MLP from the encoded raster to the GRU state.
        gru_hidden: GRU state size [-].
        num_waypoints: Predicted waypoints T [-].
        gru_input: "concat" = [waypoint, goal] (TransFuser's GRUCell(4→H)) or "sum".
        measurements: "speed" = an embedding of the ego speed is added to the encoded raster;
            "none" = no measurement is read.
        line_width: Width of the drawn stop lines [m].
        w_waypoints: Weight of the L1 waypoint loss [-].
        waypoint_l1: "mean" absolute error or the paper-style per-frame "sum".
        lambda_red: Red-light penalty weight [1/m]; 0 = pure imitation (default).
        lambda_speed: Speed penalty weight [s/m]; default 0.
        lambda_stop: Stop-sign penalty weight [s/m]; default 0.
        penalty: Penalty parameters (shared with P-CSG).
    """

    sensor_preset: str = "paper"
    depth: int = 18
    width: float = 1.0
    join_hidden: tuple[int, ...] = (256, 128)
    gru_hidden: int = 64
    num_waypoints: int = 4
    gru_input: str = "concat"
    measurements: str = "speed"
    line_width: float = 1.0
    w_waypoints: float = 1.0
    waypoint_l1: str = "mean"
    lambda_red: float = 0.0
    lambda_speed: float = 0.0
    lambda_stop: float = 0.0
    penalty: PenaltyConfig = field(default_factory=PenaltyConfig)

    #: The ``small`` preset: quarter width at the ``small`` sensors (join MLP 128 → 64 → 64).
    SMALL: ClassVar[Mapping[str, Any]] = {
        "sensor_preset": "small",
        "width": 0.25,
        "join_hidden": (64,),
    }

    def __post_init__(self) -> None:
        object.__setattr__(self, "join_hidden", tuple(int(h) for h in self.join_hidden))
        self._check_model()
        self._check_positive("width", "line_width")
        self._check_sizes("join_hidden")
        self._check_at_least(1, "gru_hidden", "num_waypoints")
        self._check_choice("gru_input", GRU_INPUTS)
        self._check_choice("measurements", MEASUREMENT_INPUTS)
        self._check_choice("waypoint_l1", WAYPOINT_L1_REDUCTIONS)
        self._check_weights("w_waypoints", "lambda_red", "lambda_speed", "lambda_stop")
        self._check_penalty_per_waypoint()

    def label_features(self) -> tuple[str, ...]:
        """The loss's labels and the raster's (``seg_topdown``)."""
        return (*BASE_LABELS, "seg_topdown")


def _cell_centres(size: int, px_per_m: float) -> torch.Tensor:
    """(size, size, 2) ego-frame (x ahead, y left) centres of the ``lidar_bev`` cells [m]:
    row 0 farthest ahead, column 0 farthest left (``docs/contracts.md`` §Observation)."""
    extent = size / px_per_m
    idx = (torch.arange(size, dtype=torch.float32) + 0.5) / px_per_m
    x = (extent - idx).view(size, 1).expand(size, size)
    y = (0.5 * extent - idx).view(1, size).expand(size, size)
    return torch.stack((x, y), dim=-1)


def privileged_raster(
    batch: Mapping[str, torch.Tensor], centres: torch.Tensor, line_width: float
) -> torch.Tensor:
    """The (B, 6, H, W) float raster of a batch (module docstring).

    Args:
        batch: ``seg_topdown`` (B, H, W) integer classes, ``traffic_light`` (B,), ``stop_sign``
            (B,), ``stop_line`` (B, 2, 2) ego-frame endpoints [m] (NaN: none).
        centres: (H, W, 2) cell centres [m] (:func:`_cell_centres`), on the batch's device.
        line_width: Width of the drawn stop lines [m].
    """
    seg = batch["seg_topdown"].to(centres.device).long()
    planes = nn.functional.one_hot(seg.clamp(0, SEG_CLASSES - 1), SEG_CLASSES)
    planes = planes.permute(0, 3, 1, 2).float()
    line = batch["stop_line"].to(centres.device, torch.float32)
    present = torch.isfinite(line).flatten(1).all(1)
    a, b = torch.nan_to_num(line[:, 0]), torch.nan_to_num(line[:, 1])
    d = b - a
    p = centres.unsqueeze(0) - a.view(-1, 1, 1, 2)  # (B, H, W, 2) from endpoint a
    t = (p * d.view(-1, 1, 1, 2)).sum(-1) / d.pow(2).sum(-1).clamp_min(1e-6).view(-1, 1, 1)
    nearest = t.clamp(0, 1).unsqueeze(-1) * d.view(-1, 1, 1, 2)
    on_line = (p - nearest).norm(dim=-1) <= 0.5 * line_width  # (B, H, W)
    light = batch["traffic_light"].to(centres.device).long()
    hazard = present & ((light == HAZARD_LIGHTS[0]) | (light == HAZARD_LIGHTS[1]))
    stop = present & (batch["stop_sign"].to(centres.device).long() == 1)
    lines = torch.stack(
        (on_line & hazard.view(-1, 1, 1), on_line & stop.view(-1, 1, 1)), dim=1
    ).float()
    return torch.cat((planes, lines), dim=1)


class PrivilegedStudent(nn.Module):
    """The privileged student network (module docstring).

    Args:
        config: Architecture and sizes.
    """

    def __init__(self, config: PrivilegedConfig) -> None:
        super().__init__()
        self.config = config
        s = config.sensors
        self.register_buffer("centres", _cell_centres(s.bev_size, s.bev_px_per_m), persistent=False)
        self.encoder = ResNet(config.depth, in_channels=RASTER_CHANNELS, width=config.width)
        c = self.encoder.out_channels
        self.speed_embedding = nn.Linear(1, c) if config.measurements == "speed" else None
        self.join = mlp([c, *config.join_hidden, config.gru_hidden], final_activation=True)
        self.decoder = WaypointGRU(config.gru_hidden, config.num_waypoints, config.gru_input)
        self.to(memory_format=torch.channels_last)  # oneDNN kernels on CPU (see PCSG)

    def forward(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The raster's labels, ``measurements`` and ``target_point`` → ``{"waypoints"}``.

        Args:
            batch: :data:`RASTER_INPUTS`, ``measurements`` (B, 4) and ``target_point`` (B, 2);
                other keys (``rgb``, ``lidar_bev``) are ignored.

        Returns:
            ``{"waypoints": (B, T, 2)}`` [m], ego frame.

        Raises:
            KeyError: An input is missing (named).
        """
        missing = [k for k in (*RASTER_INPUTS, "measurements", "target_point") if k not in batch]
        if missing:
            raise KeyError(f"the privileged student needs {missing}; the batch has {sorted(batch)}")
        raster = privileged_raster(batch, self.centres, self.config.line_width)
        feature = self.encoder.features(raster.contiguous(memory_format=torch.channels_last))
        if self.speed_embedding is not None:
            speed = batch["measurements"].to(self.centres.device, torch.float32)[:, :1]
            feature = feature + self.speed_embedding(speed)
        target = batch["target_point"].to(self.centres.device, torch.float32)
        return {"waypoints": self.decoder(self.join(feature), target)}
