"""Configuration of the P-CSG model and its training loss.

One validated dataclass, :class:`PCSGConfig`, holds the architecture, the loss weights and the
penalty parameters, so a checkpoint's ``config.json`` fully describes how its model was built and
trained. Image sizes are never stored here: they come from the named sensor preset
(``pcsg_bench.envs.sensors``), as the agent declares the preset it needs.

Presets:
  * :meth:`PCSGConfig.paper` — the paper's network (ResNet-34 RGB / ResNet-18 LiDAR at width 1,
    128-d shared/unique features, 64-d GRU) at the ``paper`` sensors; 36,866,512 parameters
    (paper: 36 M).
  * :meth:`PCSGConfig.small` — the same topology (ResNet-34 / ResNet-18, four MLPs, two decoders,
    two heads, GRU) at a quarter of the width at the ``small`` sensors, for CPU training and
    tests; 2,399,040 parameters, ≈ 7 ms/frame inference on one CPU thread.

Where the released code deviates from the paper, the paper is followed; the release's variants are
options (``waypoint_features="encoder"``, ``PenaltyConfig.release()``,
``red_light_stop_target=True``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from pcsg_bench.agents.pcsg.penalties import PenaltyConfig
from pcsg_bench.envs.sensors import SensorPreset, get_sensor_preset

#: Classes of the segmentation labels (``docs/contracts.md`` §Labels): road, non-drivable, objects, other.
NUM_SEG_CLASSES = 4
#: Traffic-light classes: 0 red, 1 yellow, 2 green, 3 none.
NUM_LIGHT_CLASSES = 4
#: Stop-sign classes: 0 not in a stop zone, 1 in an unserved stop zone.
NUM_STOP_CLASSES = 2
#: Measurements vector: speed [m/s], last steer, last throttle, last brake.
NUM_MEASUREMENTS = 4

ABLATIONS = ("no_csg", "no_penalty")


@dataclass
class PCSGConfig:
    """P-CSG architecture, loss weights and penalty parameters.

    Attributes:
        sensor_preset: Name of the sensor preset giving the rgb (H, W) and lidar_bev grid sizes.
        csg: Cross semantics generation on [bool]. False = the paper's "No CSG" ablation: no
            shared/unique MLPs, no segmentation decoders, no alignment; the encoder features and
            measurements are concatenated for the waypoint branch.
        rgb_depth: ResNet depth of the RGB encoder (18 or 34) [-]; paper 34.
        lidar_depth: ResNet depth of the LiDAR encoder (18 or 34) [-]; paper 18.
        rgb_width: Width multiplier of the RGB ResNet [-] (1.0 = 64…512 channels).
        lidar_width: Width multiplier of the LiDAR ResNet [-].
        branch_hidden: Hidden units of each of the four shared/unique MLPs [-]; 0 = one linear.
        feature_dim: Size of each shared/unique feature vector [-]; paper 128.
        fusion_hidden: Hidden layer sizes of the MLP reducing the fused vector to the GRU state.
        gru_hidden: GRU hidden state size [-]; paper 64.
        num_waypoints: Predicted waypoints T, 0.5 s apart [-]; the labels contract has 4.
        gru_input: GRU step input: "sum" = current waypoint + target point (paper/TransFuser,
            GRUCell(2→H)) or "concat" = [waypoint, target] (GRUCell(4→H)).
        waypoint_features: Waypoint branch input when csg is on: "csg" = the four shared/unique
            features (paper) or "encoder" = the raw encoder features (the release's variant).
        seg_channels: Channels of the segmentation decoders' first (lowest-resolution) map [-].
        seg_upsamples: Stride-2 transposed-conv stages in each segmentation decoder [-].
        seg_out_stride: The decoders produce logits at 1/stride of the label grid, then upsample
            bilinearly to the full grid [-].
        head_hidden: Hidden units of the traffic-light and stop-sign heads [-].
        w_waypoints: Weight of the L1 waypoint loss [-].
        waypoint_l1: "mean" = mean absolute error over (B, T, 2) (release scale, for which the
            auxiliary weights were tuned) or "sum" = the paper's Σ_t ‖w_t − w_t^gt‖₁, batch mean.
        w_front: ω_f, weight of the front-view segmentation cross-entropy [-]; release 0.5.
        w_topdown: ω_td, weight of the top-down segmentation cross-entropy [-]; release 0.5.
        w_light: ω_l, weight of the traffic-light cross-entropy [-]; release 0.3.
        w_stop: ω_s, weight of the stop-sign cross-entropy [-]; release 0.2.
        w_align: ω_a, weight of the L2 (mean squared) shared-feature alignment [-]; release 0.1.
        seg_class_weights: Cross-entropy class weights for both segmentations (road,
            non-drivable, objects, other) [-]; objects on the road emphasised.
        lambda_red: λ1 of the paper's ablation table, red-light penalty weight [1/m]; 0.5.
        lambda_speed: λ2, speed-penalty weight [s/m]; 0.01.
        lambda_stop: λ3, stop-sign penalty weight [s/m]; 0.5.
        red_light_stop_target: Release option: on red-light frames where the expert's own
            waypoints cross the stop line, use "stand still" (all zeros) as the waypoint target.
        penalty: Parameters of the penalties (see ``penalties.PenaltyConfig``).
    """

    sensor_preset: str = "paper"
    csg: bool = True
    rgb_depth: int = 34
    lidar_depth: int = 18
    rgb_width: float = 1.0
    lidar_width: float = 1.0
    branch_hidden: int = 256
    feature_dim: int = 128
    fusion_hidden: tuple[int, ...] = (256, 128)
    gru_hidden: int = 64
    num_waypoints: int = 4
    gru_input: str = "sum"
    waypoint_features: str = "csg"
    seg_channels: int = 128
    seg_upsamples: int = 3
    seg_out_stride: int = 4
    head_hidden: int = 64
    w_waypoints: float = 1.0
    waypoint_l1: str = "mean"
    w_front: float = 0.5
    w_topdown: float = 0.5
    w_light: float = 0.3
    w_stop: float = 0.2
    w_align: float = 0.1
    seg_class_weights: tuple[float, ...] = (1.0, 1.0, 5.0, 1.0)
    lambda_red: float = 0.5
    lambda_speed: float = 0.01
    lambda_stop: float = 0.5
    red_light_stop_target: bool = False
    penalty: PenaltyConfig = field(default_factory=PenaltyConfig)

    def __post_init__(self) -> None:
        # JSON turns tuples into lists and nested dataclasses into dicts: normalise back.
        self.fusion_hidden = tuple(int(h) for h in self.fusion_hidden)
        self.seg_class_weights = tuple(float(w) for w in self.seg_class_weights)
        if isinstance(self.penalty, Mapping):
            self.penalty = PenaltyConfig.from_dict(self.penalty)
        if not isinstance(self.penalty, PenaltyConfig):
            raise ValueError(f"PCSGConfig.penalty must be a PenaltyConfig, got {self.penalty!r}")
        self.sensors  # noqa: B018 - validates the preset name (ValueError listing valid names)
        for name in ("rgb_depth", "lidar_depth"):
            if getattr(self, name) not in (18, 34):
                raise ValueError(f"PCSGConfig.{name} must be 18 or 34, got {getattr(self, name)}")
        for name in ("rgb_width", "lidar_width"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"PCSGConfig.{name} must be > 0, got {v}")
        positive = (
            "feature_dim",
            "gru_hidden",
            "num_waypoints",
            "seg_channels",
            "seg_out_stride",
            "head_hidden",
        )
        for name in positive:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"PCSGConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.branch_hidden < 0 or self.seg_upsamples < 0:
            raise ValueError("PCSGConfig.branch_hidden and seg_upsamples must be >= 0")
        if any(h < 1 for h in self.fusion_hidden):
            raise ValueError(f"PCSGConfig.fusion_hidden sizes must be >= 1: {self.fusion_hidden}")
        if self.gru_input not in ("sum", "concat"):
            raise ValueError(f"PCSGConfig.gru_input must be 'sum' or 'concat': {self.gru_input!r}")
        if self.waypoint_features not in ("csg", "encoder"):
            raise ValueError(
                f"PCSGConfig.waypoint_features must be 'csg' or 'encoder': "
                f"{self.waypoint_features!r}"
            )
        if self.waypoint_l1 not in ("mean", "sum"):
            raise ValueError(
                f"PCSGConfig.waypoint_l1 must be 'mean' or 'sum': {self.waypoint_l1!r}"
            )
        weights = (
            "w_waypoints",
            "w_front",
            "w_topdown",
            "w_light",
            "w_stop",
            "w_align",
            "lambda_red",
            "lambda_speed",
            "lambda_stop",
        )
        for name in weights:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PCSGConfig.{name} must be finite and >= 0, got {v}")
        if len(self.seg_class_weights) != NUM_SEG_CLASSES or any(
            not (math.isfinite(w) and w >= 0) for w in self.seg_class_weights
        ):
            raise ValueError(
                f"PCSGConfig.seg_class_weights needs {NUM_SEG_CLASSES} finite weights >= 0, "
                f"got {self.seg_class_weights}"
            )
        if len(self.penalty.red_light_weights) != self.num_waypoints:
            raise ValueError(
                f"penalty.red_light_weights has {len(self.penalty.red_light_weights)} entries, "
                f"need one per waypoint ({self.num_waypoints})"
            )

    @property
    def sensors(self) -> SensorPreset:
        """The sensor preset (sizes of rgb, lidar_bev and the segmentation labels)."""
        return get_sensor_preset(self.sensor_preset)

    @property
    def rgb_hw(self) -> tuple[int, int]:
        """Camera (and front segmentation) grid (H, W) [px]."""
        s = self.sensors
        return (s.rgb_height, s.rgb_width)

    @property
    def bev_hw(self) -> tuple[int, int]:
        """LiDAR pseudo-image (and top-down segmentation) grid (Hb, Wb) [cells]."""
        return self.sensors.lidar_bev_shape[1:]

    @property
    def lidar_channels(self) -> int:
        """Planes of the LiDAR pseudo-image (2: below / above the height split)."""
        return self.sensors.lidar_bev_shape[0]

    @classmethod
    def paper(cls, **overrides: Any) -> PCSGConfig:
        """The paper's network at the ``paper`` sensors (≈ 36 M parameters)."""
        return cls(**overrides)

    @classmethod
    def small(cls, **overrides: Any) -> PCSGConfig:
        """Same topology at 1/4 width at the ``small`` sensors (CPU training, tests)."""
        base: dict[str, Any] = dict(
            sensor_preset="small",
            rgb_width=0.25,
            lidar_width=0.25,
            branch_hidden=64,
            feature_dim=64,
            fusion_hidden=(128,),
            gru_hidden=64,
            seg_channels=32,
            seg_upsamples=2,
            seg_out_stride=4,
            head_hidden=32,
        )
        base.update(overrides)
        return cls(**base)

    def ablation(self, name: str) -> PCSGConfig:
        """A copy with one of the paper's Table II ablations applied.

        Args:
            name: "no_csg" (csg off) or "no_penalty" (all λ = 0). λ variants are plain
                overrides, e.g. ``dataclasses.replace(cfg, lambda_red=0.3)``.

        Raises:
            ValueError: On an unknown ablation name.
        """
        if name == "no_csg":
            return dataclasses.replace(self, csg=False)
        if name == "no_penalty":
            return dataclasses.replace(self, lambda_red=0.0, lambda_speed=0.0, lambda_stop=0.0)
        raise ValueError(f"unknown ablation {name!r}; valid: {list(ABLATIONS)}")

    def to_dict(self) -> dict:
        """JSON-serialisable dict of every field (nested penalty config as a dict)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping) -> PCSGConfig:
        """Build from :meth:`to_dict` output (or its JSON round trip).

        Raises:
            ValueError: On unknown keys (listing them) or invalid values.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown PCSGConfig fields {unknown}; valid: {sorted(known)}")
        return cls(**dict(data))

    def to_json(self) -> str:
        """The config as a JSON string."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> PCSGConfig:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text))
