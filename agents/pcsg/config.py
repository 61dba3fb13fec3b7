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

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pcsg_bench.agents.brake_head import BRAKE_LABELS
from pcsg_bench.agents.model_config import BASE_LABELS, NO_PENALTY, ModelConfig
from pcsg_bench.agents.pcsg.penalties import PenaltyConfig

#: Classes of the segmentation labels (``docs/contracts.md`` §Labels): road, non-drivable, objects, other.
NUM_SEG_CLASSES = 4
#: Traffic-light classes: 0 red, 1 yellow, 2 green, 3 none.
NUM_LIGHT_CLASSES = 4
#: Stop-sign classes: 0 not in a stop zone, 1 in an unserved stop zone.
NUM_STOP_CLASSES = 2
#: Measurements vector: speed [m/s], last steer, last throttle, last brake.
NUM_MEASUREMENTS = 4

#: What the waypoint branch reads of the measurements vector: "speed" (the speed only; the last
#: controls are zeroed), "paper" (all four: speed and the last steer, throttle and brake) or
#: "none" (nothing: the sensors and the target point alone, as LateFusion and InterFuser).
MEASUREMENT_INPUTS = ("speed", "paper", "none")
#: The mask each choice applies to the measurements vector.
MEASUREMENT_MASKS = {
    "speed": (1.0, 0.0, 0.0, 0.0),
    "paper": (1.0, 1.0, 1.0, 1.0),
    "none": (0.0, 0.0, 0.0, 0.0),
}

#: GRU step inputs: "sum" (waypoint + target point) or "concat" ([waypoint, target]).
GRU_INPUTS = ("sum", "concat")
#: Reductions of the L1 waypoint loss: "mean" absolute error or the paper's per-frame "sum".
WAYPOINT_L1_REDUCTIONS = ("mean", "sum")
#: Sizes that must be >= 1 (``branch_hidden`` and ``seg_upsamples`` may be 0).
POSITIVE_SIZES = (
    "feature_dim",
    "gru_hidden",
    "num_waypoints",
    "seg_channels",
    "seg_out_stride",
    "dense_stride",
    "head_hidden",
)
#: Loss and penalty weights (finite, >= 0).
LOSS_WEIGHTS = (
    "w_waypoints",
    "w_front",
    "w_topdown",
    "w_light",
    "w_stop",
    "w_align",
    "lambda_red",
    "lambda_speed",
    "lambda_stop",
    "w_brake",
)


@dataclass(frozen=True)
class PCSGConfig(ModelConfig):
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
        measurements: What the waypoint branch reads of the 4 measurements: "speed" (default;
            speed only, as TransFuser 2021), "paper" (speed and the last steer, throttle and
            brake, the paper's Fig. 2) or "none" (the sensors and target point alone: no
            inertia through the ego's own speed, Codevilla et al. 2019). The paper's inputs
            close a loop through the agent's own controls: one braking step reads as
            "holding", and the model stops for good (``docs/agents.md`` §Measurements).
            Checkpoints written before this field existed read all four (``from_dict`` fills
            in "paper").
        num_waypoints: Predicted waypoints T, 0.5 s apart [-]; the labels contract has 4.
        gru_input: GRU step input: "sum" = current waypoint + target point (paper/TransFuser,
            GRUCell(2→H)) or "concat" = [waypoint, target] (GRUCell(4→H)).
        waypoint_features: Waypoint branch input when csg is on: "csg" = the four shared/unique
            features (paper) or "encoder" = the raw encoder features (the release's variant).
        seg_channels: Channels of the segmentation decoders' first (lowest-resolution) map [-].
        seg_upsamples: Stride-2 transposed-conv stages in each segmentation decoder [-].
        seg_out_stride: The decoders compute logits at about 1/stride of the label grid, then
            upsample them bilinearly to the ``dense_stride`` grid [-].
        dense_stride: The segmentation logits are made on, and supervised at, every
            ``dense_stride``-th label pixel / cell of each axis [-]; paper 1 (full grid). The
            ``small`` preset uses ``seg_out_stride`` itself: no upsampling, a 16× cheaper loss.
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
        brake_head: A learned brake for road users [bool]: one logit on the waypoint branch's
            fused features, trained to say whether the expert brakes for a vehicle or a
            pedestrian (:mod:`pcsg_bench.agents.brake_head`); not in the paper (False).
        w_brake: Weight of the brake head's binary cross-entropy [-].
        brake_threshold: Driving, the agent brakes when the brake head's probability exceeds
            this [-], in (0, 1).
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
    measurements: str = "speed"
    num_waypoints: int = 4
    gru_input: str = "sum"
    waypoint_features: str = "csg"
    seg_channels: int = 128
    seg_upsamples: int = 3
    seg_out_stride: int = 4
    dense_stride: int = 1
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
    brake_head: bool = False
    w_brake: float = 0.5
    brake_threshold: float = 0.5

    #: The ``small`` preset: the paper's topology at 1/4 width at the ``small`` sensors, with the
    #: segmentations on the decoders' own 1/4 grid.
    SMALL: ClassVar[Mapping[str, Any]] = {
        "sensor_preset": "small",
        "rgb_width": 0.25,
        "lidar_width": 0.25,
        "branch_hidden": 64,
        "feature_dim": 64,
        "fusion_hidden": (128,),
        "gru_hidden": 64,
        "seg_channels": 32,
        "seg_upsamples": 2,
        "seg_out_stride": 4,
        "dense_stride": 4,
        "head_hidden": 32,
    }
    #: The paper's Table II ablations (λ variants are plain overrides).
    ABLATIONS: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "no_csg": {"csg": False},
        "no_penalty": NO_PENALTY,
    }

    def __post_init__(self) -> None:
        # JSON turns tuples into lists and nested dataclasses into dicts: normalise back.
        # Frozen: normalise the sequences (lists from JSON) in place of assignment.
        object.__setattr__(self, "fusion_hidden", tuple(int(h) for h in self.fusion_hidden))
        object.__setattr__(
            self, "seg_class_weights", tuple(float(w) for w in self.seg_class_weights)
        )
        self._check_model()
        self._check_positive("rgb_width", "lidar_width")
        self._check_at_least(1, *POSITIVE_SIZES)
        self._check_at_least(0, "branch_hidden", "seg_upsamples")
        self._check_sizes("fusion_hidden")
        self._check_choice("gru_input", GRU_INPUTS)
        self._check_choice("measurements", MEASUREMENT_INPUTS)
        self._check_choice("waypoint_features", ("csg", "encoder"))
        self._check_choice("waypoint_l1", WAYPOINT_L1_REDUCTIONS)
        self._check_weights(*LOSS_WEIGHTS)
        if len(self.seg_class_weights) != NUM_SEG_CLASSES or any(
            not (math.isfinite(w) and w >= 0) for w in self.seg_class_weights
        ):
            raise ValueError(
                f"PCSGConfig.seg_class_weights needs {NUM_SEG_CLASSES} finite weights >= 0, "
                f"got {self.seg_class_weights}"
            )
        self._check_penalty_per_waypoint()
        if not 0.0 < self.brake_threshold < 1.0:
            raise ValueError(
                f"PCSGConfig.brake_threshold must be in (0, 1), got {self.brake_threshold}"
            )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PCSGConfig:
        """As :meth:`DictConfig.from_dict`; a config stored before ``measurements`` existed
        (which fed all four measurements) gets ``measurements="paper"``."""
        if "measurements" not in data:
            data = {**data, "measurements": "paper"}
        return super().from_dict(data)

    def label_features(self) -> tuple[str, ...]:
        """The base labels, plus both segmentations while cross semantics generation is on and
        the brake head's labels while it is on."""
        labels = (*BASE_LABELS, "seg_front", "seg_topdown") if self.csg else BASE_LABELS
        return (*labels, *BRAKE_LABELS) if self.brake_head else labels
