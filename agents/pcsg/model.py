"""The P-CSG network: cross-semantics-generation fusion of camera and LiDAR, GRU waypoint decoder.

Architecture (paper Fig. 2, §III-B/C; sizes for ``PCSGConfig.paper()``):

* RGB encoder ResNet-34 and LiDAR encoder ResNet-18 (2 input planes) → 512-d pooled features.
* Four MLPs (512 → 256 → 128) → RGB-shared, RGB-unique, LiDAR-shared, LiDAR-unique features.
* Cross semantics generation: RGB-shared → top-down segmentation logits on the lidar_bev grid
  (B, 4, Hb, Wb); LiDAR-shared → front-view segmentation logits on the camera grid (B, 4, H, W);
  the loss aligns RGB-shared with LiDAR-shared (L2).
* RGB-unique → traffic-light head (4 classes) and stop-sign head (2 classes).
* Optional, not in the paper (``brake_head``): the fused vector → MLP → one brake logit, "the
  expert brakes for a road user" (:mod:`pcsg_bench.agents.brake_head`).
* Waypoint branch: concat(four features, 4 measurements) → MLP → 64 = GRU initial state; with
  ``measurements="speed"`` (the default) the last steer/throttle/brake entries are zeroed;
  GRUCell(2 → 64) starting at (0, 0); each step's input is current waypoint + target point;
  Linear(64 → 2) predicts the delta, accumulated: w_t = w_{t−1} + δw_t, T = 4.

Segmentation decoders (our choice; the paper does not specify them): a vector-to-map decoder
kept cheap on purpose — Linear(feature → C·h0·w0), then ``seg_upsamples`` stride-2 transposed
convolutions (4×4 kernel, BatchNorm, ReLU; channels halve each stage), a 1×1 conv to 4 logits at
≈1/``seg_out_stride`` of the label grid, and bilinear upsampling to the grid of every
``dense_stride``-th label pixel (:mod:`pcsg_bench.agents.dense_grid`; the full grid in the paper
preset, the decoder's own grid in ``small``). A vector carries no spatial layout, so the dense
layers learn it; the low-resolution head keeps the cost small.

With ``csg=False`` (paper "No CSG"), the four MLPs, decoders and alignment are absent; the
waypoint branch gets concat(RGB encoder features, LiDAR encoder features, measurements), and the
light/stop heads read the RGB encoder features.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn

from pcsg_bench.agents.backbones import ResNet
from pcsg_bench.agents.dense_grid import dense_grid, upsample
from pcsg_bench.agents.pcsg.config import (
    MEASUREMENT_MASKS,
    NUM_LIGHT_CLASSES,
    NUM_MEASUREMENTS,
    NUM_SEG_CLASSES,
    NUM_STOP_CLASSES,
    PCSGConfig,
)

#: ImageNet statistics used to normalise the camera image (after scaling to [0, 1]).
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def mlp(sizes: list[int], final_activation: bool) -> nn.Sequential:
    """Linear layers with ReLU between them (and after the last one if ``final_activation``)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2 or final_activation:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class SegDecoder(nn.Module):
    """Vector → dense segmentation logits (see the module docstring for the design).

    Args:
        in_dim: Size of the input feature vector.
        label_hw: Label grid (H, W).
        channels: Channels of the first (lowest-resolution) map.
        num_upsamples: Stride-2 transposed-conv stages.
        out_stride: Logits are computed at about 1/out_stride of ``label_hw``.
        dense_stride: Logits are upsampled to every ``dense_stride``-th label pixel.
        num_classes: Output classes.
    """

    def __init__(
        self,
        in_dim: int,
        label_hw: tuple[int, int],
        channels: int,
        num_upsamples: int,
        out_stride: int,
        dense_stride: int = 1,
        num_classes: int = NUM_SEG_CLASSES,
    ) -> None:
        super().__init__()
        self.out_hw = dense_grid(label_hw, dense_stride)
        scale = out_stride * 2**num_upsamples
        self.base_hw = (
            max(1, math.ceil(label_hw[0] / scale)),
            max(1, math.ceil(label_hw[1] / scale)),
        )
        self.channels = channels
        self.fc = nn.Linear(in_dim, channels * self.base_hw[0] * self.base_hw[1])
        stages: list[nn.Module] = []
        c = channels
        for _ in range(num_upsamples):
            c_out = max(8, c // 2)
            stages += [
                nn.ConvTranspose2d(c, c_out, 4, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
            ]
            c = c_out
        self.up = nn.Sequential(*stages)
        self.head = nn.Conv2d(c, num_classes, 1)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """(B, in_dim) → (B, num_classes, H, W) logits."""
        x = F.relu(self.fc(z)).view(z.shape[0], self.channels, *self.base_hw)
        return upsample(self.head(self.up(x)), self.out_hw)


class WaypointGRU(nn.Module):
    """Autoregressive GRU waypoint decoder (TransFuser / P-CSG).

    Args:
        hidden: GRU state size (the fused feature is reduced to this).
        num_waypoints: T.
        input_mode: "sum" (waypoint + target, 2 inputs) or "concat" ([waypoint, target], 4).
    """

    def __init__(self, hidden: int, num_waypoints: int, input_mode: str = "sum") -> None:
        super().__init__()
        if input_mode not in ("sum", "concat"):
            raise ValueError(f"GRU input_mode must be 'sum' or 'concat', got {input_mode!r}")
        self.input_mode = input_mode
        self.num_waypoints = num_waypoints
        self.cell = nn.GRUCell(2 if input_mode == "sum" else 4, hidden)
        self.output = nn.Linear(hidden, 2)

    def forward(self, h: torch.Tensor, target_point: torch.Tensor) -> torch.Tensor:
        """(B, hidden) initial state, (B, 2) target → (B, T, 2) waypoints [m]."""
        x = h.new_zeros(h.shape[0], 2)  # start symbol (0, 0): the ego origin
        out = []
        for _ in range(self.num_waypoints):
            x_in = x + target_point if self.input_mode == "sum" else torch.cat([x, target_point], 1)
            h = self.cell(x_in, h)
            x = x + self.output(h)
            out.append(x)
        return torch.stack(out, dim=1)


def normalize_rgb(rgb: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """uint8 (B, H, W, 3) → float (B, 3, H, W): /255, then ImageNet mean/std."""
    x = rgb.permute(0, 3, 1, 2).float().div_(255.0)
    return (x - mean) / std


def check_inputs(
    batch: Mapping[str, torch.Tensor], rgb_hw: tuple[int, int], bev_shape: tuple[int, int, int]
) -> None:
    """Validate the observation tensors of a batch against the sensor preset.

    Args:
        batch: Observation tensors (``rgb``, ``lidar_bev``, ``measurements``, ``target_point``).
        rgb_hw: Expected camera (H, W).
        bev_shape: Expected LiDAR pseudo-image (2, Hb, Wb).

    Raises:
        KeyError: A key is missing (named).
        ValueError: A shape or dtype differs from the contract (named with both shapes).
    """
    expected = {
        "rgb": (*rgb_hw, 3),
        "lidar_bev": tuple(bev_shape),
        "measurements": (NUM_MEASUREMENTS,),
        "target_point": (2,),
    }
    for key, shape in expected.items():
        if key not in batch:
            raise KeyError(f"model input needs {key!r}; batch has {sorted(batch)}")
        t = batch[key]
        if t.dim() != len(shape) + 1 or tuple(t.shape[1:]) != shape:
            raise ValueError(
                f"{key} must have shape (B, {', '.join(map(str, shape))}), got {tuple(t.shape)}"
            )
    if batch["rgb"].dtype != torch.uint8:
        raise ValueError(f"rgb must be uint8 (0..255), got {batch['rgb'].dtype}")
    b = batch["rgb"].shape[0]
    sizes = {k: batch[k].shape[0] for k in expected}
    if any(s != b for s in sizes.values()):
        raise ValueError(f"inconsistent batch sizes {sizes}")


class PCSG(nn.Module):
    """P-CSG driving network (see the module docstring).

    Args:
        config: Architecture and sizes (loss fields are ignored here).
    """

    def __init__(self, config: PCSGConfig) -> None:
        super().__init__()
        self.config = config
        self.rgb_hw = config.rgb_hw
        self.bev_shape = (config.lidar_channels, *config.bev_hw)
        self.register_buffer(
            "rgb_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False
        )
        self.register_buffer(
            "rgb_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False
        )
        # Not persistent: the mask follows the config, so checkpoints keep their state keys.
        self.register_buffer(
            "measurement_mask",
            torch.tensor(MEASUREMENT_MASKS[config.measurements]).view(1, NUM_MEASUREMENTS),
            persistent=False,
        )
        self.rgb_encoder = ResNet(config.rgb_depth, in_channels=3, width=config.rgb_width)
        self.lidar_encoder = ResNet(
            config.lidar_depth, in_channels=config.lidar_channels, width=config.lidar_width
        )
        c_rgb, c_lidar = self.rgb_encoder.out_channels, self.lidar_encoder.out_channels
        f = config.feature_dim

        def branch(c_in: int) -> nn.Sequential:
            hidden = [config.branch_hidden] if config.branch_hidden > 0 else []
            return mlp([c_in, *hidden, f], final_activation=False)

        if config.csg:
            self.rgb_shared = branch(c_rgb)
            self.rgb_unique = branch(c_rgb)
            self.lidar_shared = branch(c_lidar)
            self.lidar_unique = branch(c_lidar)
            self.topdown_decoder = SegDecoder(
                f,
                config.bev_hw,
                config.seg_channels,
                config.seg_upsamples,
                config.seg_out_stride,
                config.dense_stride,
            )
            self.front_decoder = SegDecoder(
                f,
                config.rgb_hw,
                config.seg_channels,
                config.seg_upsamples,
                config.seg_out_stride,
                config.dense_stride,
            )
            head_in = f
            fused = 4 * f if config.waypoint_features == "csg" else c_rgb + c_lidar
        else:
            head_in = c_rgb
            fused = c_rgb + c_lidar
        self.light_head = mlp([head_in, config.head_hidden, NUM_LIGHT_CLASSES], False)
        self.stop_head = mlp([head_in, config.head_hidden, NUM_STOP_CLASSES], False)
        self.fusion = mlp(
            [fused + NUM_MEASUREMENTS, *config.fusion_hidden, config.gru_hidden],
            final_activation=True,
        )
        self.decoder = WaypointGRU(config.gru_hidden, config.num_waypoints, config.gru_input)
        if config.brake_head:  # absent otherwise: checkpoints without it keep their state keys
            self.brake_head = mlp([fused + NUM_MEASUREMENTS, config.head_hidden, 1], False)
        # Channels-last (NHWC) convolutions: on CPU this selects the oneDNN kernels even at batch
        # 1 (≈ 20 % faster inference for the small preset); cuDNN supports it as well.
        self.to(memory_format=torch.channels_last)

    def forward(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Run the network on a batch of observations.

        Args:
            batch: ``rgb`` uint8 (B, H, W, 3); ``lidar_bev`` float (B, 2, Hb, Wb);
                ``measurements`` float (B, 4) = speed [m/s], steer, throttle, brake;
                ``target_point`` float (B, 2) [m], ego frame. Extra keys are ignored.

        Returns:
            ``waypoints`` (B, T, 2) [m] ego frame; ``traffic_light`` (B, 4) and ``stop_sign``
            (B, 2) logits; with csg also ``seg_front`` (B, 4, H', W'), ``seg_topdown``
            (B, 4, Hb', Wb') logits on the ``dense_stride`` grids and ``rgb_shared``, ``lidar_shared`` (B, feature_dim);
            with the brake head ``brake`` (B,) logits (:mod:`pcsg_bench.agents.brake_head`).
        """
        check_inputs(batch, self.rgb_hw, self.bev_shape)
        dev = self.rgb_mean.device
        cl = torch.channels_last
        rgb = normalize_rgb(batch["rgb"].to(dev), self.rgb_mean, self.rgb_std)
        rgb = rgb.contiguous(memory_format=cl)
        lidar = batch["lidar_bev"].to(dev, torch.float32).contiguous(memory_format=cl)
        meas = batch["measurements"].to(dev, torch.float32) * self.measurement_mask
        target = batch["target_point"].to(dev, torch.float32)

        f_rgb = self.rgb_encoder.features(rgb)
        f_lidar = self.lidar_encoder.features(lidar)
        out: dict[str, torch.Tensor] = {}
        if self.config.csg:
            rs, ru = self.rgb_shared(f_rgb), self.rgb_unique(f_rgb)
            ls, lu = self.lidar_shared(f_lidar), self.lidar_unique(f_lidar)
            out["seg_topdown"] = self.topdown_decoder(rs)  # RGB-shared → top-down (LiDAR grid)
            out["seg_front"] = self.front_decoder(ls)  # LiDAR-shared → front view (camera grid)
            out["rgb_shared"], out["lidar_shared"] = rs, ls
            head_in = ru
            if self.config.waypoint_features == "csg":
                fused = torch.cat([rs, ru, ls, lu, meas], dim=1)
            else:
                fused = torch.cat([f_rgb, f_lidar, meas], dim=1)
        else:
            head_in = f_rgb
            fused = torch.cat([f_rgb, f_lidar, meas], dim=1)
        out["traffic_light"] = self.light_head(head_in)
        out["stop_sign"] = self.stop_head(head_in)
        out["waypoints"] = self.decoder(self.fusion(fused), target)
        if self.config.brake_head:
            out["brake"] = self.brake_head(fused)[:, 0]
        return out
