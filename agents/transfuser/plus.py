"""TransFuser+ (Chitta et al., TPAMI 2022, "TransFuser: Imitation with Transformer-Based Sensor
Fusion"): the TransFuser backbone with the auxiliary perception heads of the journal version.

The backbone, fusion and waypoint head are :class:`~pcsg_bench.agents.transfuser.model.TransFuser`'s
(ResNet-34 / ResNet-18 here, where the TPAMI model uses RegNetY-3.2GF branches). On top:

* **Image decoder** (depth and front semantics): a light feature pyramid over the fused image
  maps. A 1×1 conv takes the stride-32 map to ``decoder_channels`` (D) channels; for each finer
  stage down to ``image_stride`` the map is upsampled ×2 (bilinear, to the stage's size), the
  stage's own map is added through a 1×1 conv (lateral connection), then a 3×3 conv + ReLU.
  Two heads read the result: depth (3×3 conv + ReLU, 1×1 conv to 1 plane, sigmoid = depth /
  ``depth_max``) and ``seg_front`` (1×1 conv to 4 classes); both are upsampled bilinearly to
  the camera grid.
* **BEV decoder** (map and detection): the same pyramid over the fused LiDAR maps, down to
  ``bev_stride`` (4: a 64 × 64 grid of 0.5 m cells at the ``paper`` sensors, 32 × 32 of 1 m at
  ``small``). ``seg_topdown`` (1×1 conv to 4 classes, upsampled to the lidar_bev grid) and the
  CenterNet heads (each 3×3 conv + ReLU, 1×1 conv) read it at that stride: ``det_heatmap`` (one
  logit plane per detected class; bias initialised to a 0.1 prior as the release),
  ``det_size`` (length, width [m]), ``det_yaw`` (sin, cos of the yaw relative to the ego
  heading), ``det_offset`` (sub-cell offset of the centre, row and column, in cells) and
  ``det_speed`` (m/s). With ``shared_det_head`` (the ``small`` preset) one 3×3 conv + ReLU
  and one 1×1 conv produce all of these planes at once (four fewer convolutions per step).
  Targets and losses: :mod:`pcsg_bench.agents.transfuser.plus_loss`.
* **Traffic-light and stop-sign heads** (ours; the TPAMI model has none): MLPs on the pooled
  image feature (4 and 2 classes), so validation reports their accuracy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import torch
from torch import nn

from pcsg_bench.agents.dense_grid import dense_grid, upsample
from pcsg_bench.agents.pcsg.config import NUM_LIGHT_CLASSES, NUM_SEG_CLASSES, NUM_STOP_CLASSES
from pcsg_bench.agents.pcsg.model import mlp
from pcsg_bench.agents.transfuser.config import STAGE_STRIDES, TransFuserPlusConfig
from pcsg_bench.agents.transfuser.model import TransFuser

__all__ = ["DET_HEADS", "PyramidDecoder", "TransFuserPlus"]

#: CenterNet regression heads and their output planes (the heatmap has one per class).
DET_HEADS = {"det_size": 2, "det_yaw": 2, "det_offset": 2, "det_speed": 1}
#: Prior probability the heatmap's bias starts at (the release's center_net_bias_init_with_prob).
HEATMAP_PRIOR = 0.1


class PyramidDecoder(nn.Module):
    """Top-down feature pyramid from the stride-32 map to ``stride`` (module docstring).

    Args:
        in_channels: Channels of the four stage maps (strides 4, 8, 16, 32).
        channels: Output channels D.
        stride: Output stride, one of 4, 8, 16, 32.
    """

    def __init__(self, in_channels: tuple[int, ...], channels: int, stride: int) -> None:
        super().__init__()
        self.first = STAGE_STRIDES.index(stride)  # finest stage used
        self.lateral = nn.ModuleList(nn.Conv2d(c, channels, 1) for c in in_channels[self.first :])
        self.smooth = nn.ModuleList(
            nn.Sequential(nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(inplace=True))
            for _ in in_channels[self.first :]
        )

    def forward(self, maps: list[torch.Tensor]) -> torch.Tensor:
        """Four stage maps → (B, D, H_stride, W_stride)."""
        used = maps[self.first :]
        x = self.smooth[-1](self.lateral[-1](used[-1]))
        for level in range(len(used) - 2, -1, -1):
            m = used[level]
            x = upsample(x, m.shape[-2:])
            x = self.smooth[level](x + self.lateral[level](m))
        return x


def conv_head(channels: int, out: int) -> nn.Sequential:
    """3×3 conv + ReLU, then a 1×1 conv to ``out`` planes."""
    return nn.Sequential(
        nn.Conv2d(channels, channels, 3, padding=1),
        nn.ReLU(inplace=True),
        nn.Conv2d(channels, out, 1),
    )


class TransFuserPlus(TransFuser):
    """TransFuser+ network (see the module docstring).

    Args:
        config: Architecture and sizes (loss fields are ignored here).
    """

    def __init__(self, config: TransFuserPlusConfig) -> None:
        super().__init__(config)
        d = config.decoder_channels
        stages = self.rgb_encoder.stage_channels
        self.image_decoder = PyramidDecoder(stages, d, config.image_stride)
        self.depth_head = conv_head(d, 1)
        self.seg_front_head = nn.Conv2d(d, NUM_SEG_CLASSES, 1)
        self.bev_decoder = PyramidDecoder(stages, d, config.bev_stride)
        self.seg_topdown_head = nn.Conv2d(d, NUM_SEG_CLASSES, 1)
        prior_logit = -math.log((1 - HEATMAP_PRIOR) / HEATMAP_PRIOR)
        classes = len(config.det_classes)
        if config.shared_det_head:
            # One 3×3 trunk and one 1×1 output for every CenterNet plane (heatmap first).
            self.det_shared = conv_head(d, classes + sum(DET_HEADS.values()))
            nn.init.constant_(self.det_shared[-1].bias[:classes], prior_logit)
        else:
            self.det_heatmap = conv_head(d, classes)
            nn.init.constant_(self.det_heatmap[-1].bias, prior_logit)
            self.det_heads = nn.ModuleDict({k: conv_head(d, n) for k, n in DET_HEADS.items()})
        c = self.rgb_encoder.out_channels
        self.light_head = mlp([c, config.head_hidden, NUM_LIGHT_CLASSES], False)
        self.stop_head = mlp([c, config.head_hidden, NUM_STOP_CLASSES], False)
        # The grids of the dense outputs: every dense_stride-th label pixel / cell.
        self.dense_rgb_hw = dense_grid(self.rgb_hw, config.dense_stride)
        self.dense_bev_hw = dense_grid(self.bev_shape[1:], config.dense_stride)
        self.finish_init()

    def forward(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Waypoints and every auxiliary output.

        Args:
            batch: Observation tensors as for ``PCSG.forward``.

        Returns:
            ``waypoints`` (B, T, 2) [m]; ``depth`` (B, H', W') depth / depth_max in (0, 1);
            ``seg_front`` (B, 4, H', W') and ``seg_topdown`` (B, 4, Hb', Wb') logits, on the
            label grids subsampled by ``dense_stride`` (H' = ceil(H / dense_stride), ...);
            ``det_heatmap`` (B, classes, Hd, Wd) logits, ``det_size`` / ``det_yaw`` /
            ``det_offset`` (B, 2, Hd, Wd), ``det_speed`` (B, 1, Hd, Wd) at the BEV decoder's
            stride; ``traffic_light`` (B, 4) and ``stop_sign`` (B, 2) logits.
        """
        img_maps, lidar_maps = self.encode(batch)
        out = {"waypoints": self.waypoints(img_maps[-1], lidar_maps[-1], batch)}
        image = self.image_decoder(img_maps)
        out["depth"] = torch.sigmoid(upsample(self.depth_head(image), self.dense_rgb_hw))[:, 0]
        out["seg_front"] = upsample(self.seg_front_head(image), self.dense_rgb_hw)
        bev = self.bev_decoder(lidar_maps)
        out["seg_topdown"] = upsample(self.seg_topdown_head(bev), self.dense_bev_hw)
        out.update(self._detect(bev))
        pooled = img_maps[-1].mean(dim=(2, 3))
        out["traffic_light"] = self.light_head(pooled)
        out["stop_sign"] = self.stop_head(pooled)
        return out

    def _detect(self, bev: torch.Tensor) -> dict[str, torch.Tensor]:
        """The CenterNet outputs at the BEV decoder's stride (separate or shared heads)."""
        if not self.config.shared_det_head:
            out = {"det_heatmap": self.det_heatmap(bev)}
            out.update({key: head(bev) for key, head in self.det_heads.items()})
            return out
        planes = [len(self.config.det_classes), *DET_HEADS.values()]
        parts = torch.split(self.det_shared(bev), planes, dim=1)
        return dict(zip(["det_heatmap", *DET_HEADS], parts, strict=True))
