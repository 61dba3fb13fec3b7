"""The grid of a model's dense outputs (segmentation, depth): every ``stride``-th label pixel.

A dense auxiliary output need not be made at the full label resolution: a model may predict,
and be supervised on, the grid ``label[..., ::stride, ::stride]`` (TransFuser+'s and P-CSG's
``dense_stride``). On a CPU the full-resolution bilinear upsampling and cross-entropy of the
dense heads cost about a sixth of a ``small`` training step; at stride 4 they are 16× cheaper.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

__all__ = ["dense_grid", "dense_labels", "upsample"]


def dense_grid(hw: tuple[int, ...], stride: int) -> tuple[int, int]:
    """Size of ``label[..., ::stride, ::stride]`` for a label grid ``hw``."""
    return (math.ceil(hw[0] / stride), math.ceil(hw[1] / stride))


def dense_labels(labels: torch.Tensor, stride: int) -> torch.Tensor:
    """Every ``stride``-th pixel of a (..., H, W) label map, the grid of :func:`dense_grid`."""
    return labels if stride == 1 else labels[..., ::stride, ::stride]


def upsample(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear upsampling of (B, C, h, w) maps to ``size`` (a no-op when already that size)."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)
