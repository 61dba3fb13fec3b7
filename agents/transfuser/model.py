"""TransFuser (Prakash, Chitta, Geiger, CVPR 2021): multi-scale transformer fusion of camera and
LiDAR, and the two-branch backbone the Geometric Fusion and TransFuser+ models share.

Architecture (sizes of ``TransFuserConfig.paper()``):

* Image branch ResNet-34 (3 planes, ImageNet-normalised) and LiDAR-BEV branch ResNet-18
  (2 planes), run stage by stage (:meth:`ResNet.stem`, :attr:`ResNet.stages`).
* After each of the 4 stages (channels C = 64, 128, 256, 512) both feature maps are
  average-pooled to the ``anchors`` grid (8 × 8), flattened to tokens (64 image + 64 LiDAR), and
  a GPT-style transformer (:class:`FusionTransformer`) runs on the 128 tokens: token + learned
  positional embedding (one per token) + learned velocity embedding (Linear(1 → C) of the
  measured speed, ``measurements[:, 0]``), dropout, ``n_layers`` = 8 pre-LN blocks (multi-head
  self-attention with 4 heads, then an MLP C → 4C → C with ReLU; dropout on the attention
  weights and both residual branches), a final LayerNorm. Its outputs are reshaped to the two
  anchor grids, upsampled bilinearly to each branch's feature-map size and **added** to that
  branch before the next stage.
* The last feature maps are globally average-pooled (512-d each) and summed; an MLP
  512 → 256 → 128 → 64 (ReLU) gives the state of the GRU waypoint decoder, GRUCell(4 → 64) with
  [waypoint, target point] inputs (TransFuser's ``gru_concat_target_point``), T = 4 deltas
  accumulated from (0, 0).

Linear layers of the transformers are initialised N(0, 0.02) with zero bias and LayerNorms to
(1, 0), as the reference GPT; the positional embeddings start at zero.

:class:`TwoBranchNet` is the backbone + head without the fusion: subclasses give the four fusion
modules (``(img, lidar, speed) -> (img, lidar)``), so TransFuser, Geometric Fusion and
TransFuser+ differ only there and in their extra heads.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from pcsg_bench.agents.backbones import ResNet
from pcsg_bench.agents.dense_grid import upsample
from pcsg_bench.agents.pcsg.model import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    WaypointGRU,
    check_inputs,
    mlp,
    normalize_rgb,
)
from pcsg_bench.agents.transfuser.config import TransFuserConfig

__all__ = ["FusionTransformer", "TransFuser", "TransformerFusion", "TwoBranchNet"]

#: Standard deviation of the transformers' initial linear weights (GPT-2, TransFuser).
GPT_INIT_STD = 0.02


class GPTBlock(nn.Module):
    """Pre-LN transformer block: x + attn(LN(x)), then x + MLP(LN(x)).

    Args:
        channels: Token size C.
        heads: Attention heads (divide C).
        expansion: MLP hidden = expansion · C.
        dropout: On the attention weights and both residual branches.
    """

    def __init__(self, channels: int, heads: int, expansion: int, dropout: float) -> None:
        super().__init__()
        self.ln1 = nn.LayerNorm(channels)
        self.attn = nn.MultiheadAttention(channels, heads, dropout=dropout, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.ln2 = nn.LayerNorm(channels)
        self.mlp = nn.Sequential(
            nn.Linear(channels, expansion * channels),
            nn.ReLU(inplace=True),
            nn.Linear(expansion * channels, channels),
            nn.Dropout(dropout),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, N, C) → (B, N, C)."""
        h = self.ln1(x)
        x = x + self.drop(self.attn(h, h, h, need_weights=False)[0])
        return x + self.mlp(self.ln2(x))


class FusionTransformer(nn.Module):
    """The GPT of one fusion scale, over the image and LiDAR anchor tokens.

    Args:
        channels: Token size C (the stage width).
        num_tokens: Image + LiDAR tokens (2 · anchor cells).
        config: Layers, heads, expansion and dropout.
    """

    def __init__(self, channels: int, num_tokens: int, config: TransFuserConfig) -> None:
        super().__init__()
        self.pos_emb = nn.Parameter(torch.zeros(1, num_tokens, channels))
        self.vel_emb = nn.Linear(1, channels)
        self.drop = nn.Dropout(config.dropout)
        self.blocks = nn.Sequential(
            *(
                GPTBlock(channels, config.n_heads, config.block_exp, config.dropout)
                for _ in range(config.n_layers)
            )
        )
        self.ln_f = nn.LayerNorm(channels)
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.normal_(m.weight, 0.0, GPT_INIT_STD)
                nn.init.zeros_(m.bias)
            elif isinstance(m, nn.MultiheadAttention):
                nn.init.normal_(m.in_proj_weight, 0.0, GPT_INIT_STD)
                nn.init.zeros_(m.in_proj_bias)
            elif isinstance(m, nn.LayerNorm):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def forward(self, tokens: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """(B, N, C) tokens and (B, 1) speed [m/s] → (B, N, C)."""
        x = self.drop(tokens + self.pos_emb + self.vel_emb(speed)[:, None, :])
        return self.ln_f(self.blocks(x))


def to_tokens(x: torch.Tensor, anchors: tuple[int, int]) -> torch.Tensor:
    """(B, C, H, W) → average-pooled to the anchor grid, (B, rows·cols, C) row-major."""
    return F.adaptive_avg_pool2d(x, anchors).flatten(2).transpose(1, 2)


def from_tokens(
    tokens: torch.Tensor, anchors: tuple[int, int], size: tuple[int, int]
) -> torch.Tensor:
    """(B, rows·cols, C) → (B, C, rows, cols), upsampled bilinearly to ``size``."""
    grid = tokens.transpose(1, 2).reshape(tokens.shape[0], tokens.shape[2], *anchors)
    return upsample(grid, size)


class TransformerFusion(nn.Module):
    """One TransFuser fusion step: pool both maps, run the GPT, add its upsampled outputs.

    Args:
        channels: Width of both branches at this stage.
        config: Anchors and transformer sizes.
    """

    def __init__(self, channels: int, config: TransFuserConfig) -> None:
        super().__init__()
        self.anchors = (int(config.anchors[0]), int(config.anchors[1]))
        n = self.anchors[0] * self.anchors[1]
        self.transformer = FusionTransformer(channels, 2 * n, config)

    def forward(
        self, img: torch.Tensor, lidar: torch.Tensor, speed: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Exchange features between the branches (shapes unchanged)."""
        a = self.anchors
        n = a[0] * a[1]
        tokens = torch.cat([to_tokens(img, a), to_tokens(lidar, a)], dim=1)
        out = self.transformer(tokens, speed)
        img = img + from_tokens(out[:, :n], a, img.shape[-2:])
        lidar = lidar + from_tokens(out[:, n:], a, lidar.shape[-2:])
        return img, lidar


class TwoBranchNet(nn.Module):
    """Image and LiDAR ResNets fused after every stage, pooled sum → MLP → GRU waypoints.

    Subclasses implement :meth:`make_fusions`. Inputs and outputs as ``PCSG``/``LateFusion``:
    a batch dict in, ``{"waypoints": (B, T, 2)}`` (ego frame, metres) out.

    Args:
        config: A TransFuser-family config (depths, width, join MLP, GRU).
    """

    def __init__(self, config: Any) -> None:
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
        self.rgb_encoder = ResNet(config.rgb_depth, in_channels=3, width=config.width)
        self.lidar_encoder = ResNet(
            config.lidar_depth, in_channels=config.lidar_channels, width=config.width
        )
        self.fusions = self.make_fusions(self.rgb_encoder.stage_channels)
        c = self.rgb_encoder.out_channels
        self.join = mlp([c, *config.join_hidden, config.gru_hidden], final_activation=True)
        self.decoder = WaypointGRU(config.gru_hidden, config.num_waypoints, config.gru_input)

    def make_fusions(self, channels: tuple[int, int, int, int]) -> nn.ModuleList:
        """The four fusion modules, one per stage width in ``channels``."""
        raise NotImplementedError

    def finish_init(self) -> None:
        """Subclasses call this last in ``__init__``: channels-last for the oneDNN kernels."""
        self.to(memory_format=torch.channels_last)  # oneDNN kernels on CPU (see PCSG)

    def encode(
        self, batch: Mapping[str, torch.Tensor]
    ) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """The fused feature maps of both branches after each of the four stages.

        Args:
            batch: Observation tensors as for ``PCSG.forward``.

        Returns:
            ``(image_maps, lidar_maps)``, four (B, C_s, H_s, W_s) maps each (strides 4 … 32).
        """
        check_inputs(batch, self.rgb_hw, self.bev_shape)
        dev = self.rgb_mean.device
        cl = torch.channels_last
        rgb = normalize_rgb(batch["rgb"].to(dev), self.rgb_mean, self.rgb_std)
        lidar = batch["lidar_bev"].to(dev, torch.float32).contiguous(memory_format=cl)
        speed = batch["measurements"].to(dev, torch.float32)[:, :1]
        img = self.rgb_encoder.stem(rgb.contiguous(memory_format=cl))
        lid = self.lidar_encoder.stem(lidar)
        img_maps, lidar_maps = [], []
        stages = zip(self.rgb_encoder.stages, self.lidar_encoder.stages, self.fusions, strict=True)
        for img_stage, lidar_stage, fuse in stages:
            img, lid = fuse(img_stage(img), lidar_stage(lid), speed)
            img_maps.append(img)
            lidar_maps.append(lid)
        return img_maps, lidar_maps

    def waypoints(
        self, img: torch.Tensor, lidar: torch.Tensor, batch: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """Pooled sum of the last maps → join MLP → GRU: (B, T, 2) waypoints [m]."""
        fused = img.mean(dim=(2, 3)) + lidar.mean(dim=(2, 3))
        target = batch["target_point"].to(fused.device, torch.float32)
        return self.decoder(self.join(fused), target)

    def forward(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``rgb``, ``lidar_bev``, ``measurements``, ``target_point`` → ``{"waypoints"}``.

        Args:
            batch: Observation tensors as for ``PCSG.forward``.

        Returns:
            ``{"waypoints": (B, T, 2)}`` [m], ego frame.
        """
        img_maps, lidar_maps = self.encode(batch)
        return {"waypoints": self.waypoints(img_maps[-1], lidar_maps[-1], batch)}


class TransFuser(TwoBranchNet):
    """TransFuser network (see the module docstring).

    Args:
        config: Architecture and sizes (loss fields are ignored here).
    """

    def __init__(self, config: TransFuserConfig) -> None:
        super().__init__(config)
        self.finish_init()

    def make_fusions(self, channels: tuple[int, int, int, int]) -> nn.ModuleList:
        """One :class:`TransformerFusion` per stage."""
        return nn.ModuleList(TransformerFusion(c, self.config) for c in channels)
