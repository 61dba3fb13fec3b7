"""TransFuser+'s training loss: imitation plus depth, semantics, BEV map, CenterNet, light heads.

.. math::
    \\mathcal{L} = \\mathcal{L}_{imit} + w_d L_1(\\hat d, d / d_{max}) + w_f CE_f + w_{td} CE_{td}
      + w_h FL_{heat} + w_s L_1^{size} + w_y L_1^{yaw} + w_o L_1^{off} + w_v L_1^{speed}
      + w_l CE_l + w_{ss} CE_{ss}

``L_imit`` is LateFusion's (L1 waypoints + optional penalties, λ = 0 by default).

CenterNet targets (:func:`centernet_targets`, Zhou et al. 2019, vectorised over the batch and the
32 box slots) from the ``boxes`` label (B, 32, 7) = (x, y, length, width, yaw, speed, class), ego
frame, NaN rows beyond the present objects. A box of a detected class lies at the continuous
detection-grid position ``row = (E − x)/s``, ``col = (E/2 − y)/s`` (E = 32 m, s = cell size =
``bev_stride / bev_px_per_m``; row 0 farthest ahead, column 0 farthest left, as ``lidar_bev``);
its centre cell is ``(⌊row⌋, ⌊col⌋)`` and the offset target is the remainder (in [0, 1)). The
heatmap target is, per class, the maximum over its boxes of ``exp(−d²/(2σ²))`` (d: cell distance
to the centre cell; 1 exactly there), with σ = (2r + 1)/6 and r = max(``det_min_radius``,
⌊CenterNet's Gaussian radius of the box's (length, width) in cells at IoU ``det_min_overlap``⌋).
The heatmap loss is CenterNet's penalty-reduced focal loss (α = 2, β = 4) normalised by the
number of centres; size (length, width [m]), yaw (sin, cos), offset and speed [m/s] are L1 at the
centre cells, averaged over the boxes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
import torch.nn.functional as F

from pcsg_bench.agents.dense_grid import dense_labels
from pcsg_bench.agents.pcsg.loss import imitation_loss, label_tensor
from pcsg_bench.agents.transfuser.config import TransFuserPlusConfig

__all__ = ["TransFuserPlusLoss", "centernet_targets", "focal_loss", "gaussian_radius"]

#: Focal-loss exponents of CenterNet (positive focusing α, negative down-weighting β).
FOCAL_ALPHA = 2.0
FOCAL_BETA = 4.0
#: Auxiliary term → the config field weighing it.
AUX_WEIGHTS = {
    "depth": "w_depth",
    "seg_front": "w_seg_front",
    "seg_topdown": "w_seg_topdown",
    "det_heatmap": "w_det_heatmap",
    "det_size": "w_det_size",
    "det_yaw": "w_det_yaw",
    "det_offset": "w_det_offset",
    "det_speed": "w_det_speed",
    "traffic_light": "w_light",
    "stop_sign": "w_stop",
}
#: The dense labels, read on the ``dense_stride`` grid of the model's dense outputs.
DENSE_LABELS = ("depth", "seg_front", "seg_topdown")
#: Columns of the ``boxes`` label.
BOX_X, BOX_Y, BOX_LENGTH, BOX_WIDTH, BOX_YAW, BOX_SPEED, BOX_CLASS = range(7)


def gaussian_radius(height: torch.Tensor, width: torch.Tensor, min_overlap: float) -> torch.Tensor:
    """CenterNet's radius: the largest centre shift keeping IoU ≥ ``min_overlap`` (three cases).

    Each case is the positive root of a quadratic a·r² + b·r + c = 0, taken as
    (−b + √(b² − 4ac)) / (2a); CenterNet's code divides the last two by 2 instead of 2a, which
    over-states them.

    Args:
        height: Box extents along the rows [cells].
        width: Box extents along the columns [cells].
        min_overlap: IoU bound in (0, 1).

    Returns:
        The radius [cells], same shape.
    """
    o, s, p = min_overlap, height + width, height * width
    r1 = (s + torch.sqrt(s**2 - 4 * p * (1 - o) / (1 + o))) / 2
    r2 = (2 * s + torch.sqrt((2 * s) ** 2 - 16 * (1 - o) * p)) / 8
    r3 = (-2 * o * s + torch.sqrt((2 * o * s) ** 2 - 16 * o * (o - 1) * p)) / (8 * o)
    return torch.minimum(torch.minimum(r1, r2), r3)


def centernet_targets(
    boxes: torch.Tensor, config: TransFuserPlusConfig, grid: tuple[int, int]
) -> dict[str, torch.Tensor]:
    """Heatmap and regression targets of a batch of ``boxes`` (module docstring).

    Args:
        boxes: (B, N, 7) float, NaN rows for absent objects.
        config: Detected classes, radius parameters, the sensor preset and BEV stride.
        grid: (Hd, Wd) detection grid.

    Returns:
        ``heatmap`` (B, classes, Hd, Wd); ``index`` (B, N) int64 flat centre cell; ``mask``
        (B, N) bool (a box of a detected class in the grid); ``size``, ``yaw``, ``offset``
        (B, N, 2) and ``speed`` (B, N, 1) regression targets (defined where ``mask``).
    """
    s = config.sensors
    cell = config.bev_stride / s.bev_px_per_m
    ext = s.bev_range_m
    hd, wd = grid
    boxes = torch.nan_to_num(boxes.float(), nan=-1e4)  # NaN rows fall outside the grid
    row = (ext - boxes[..., BOX_X]) / cell
    col = (0.5 * ext - boxes[..., BOX_Y]) / cell
    r0, c0 = torch.floor(row), torch.floor(col)
    classes = torch.tensor(config.det_classes, device=boxes.device, dtype=boxes.dtype)
    onehot = boxes[..., BOX_CLASS, None] == classes  # (B, N, classes)
    mask = onehot.any(-1) & (r0 >= 0) & (r0 < hd) & (c0 >= 0) & (c0 < wd)
    radius = gaussian_radius(
        boxes[..., BOX_LENGTH].abs() / cell,
        boxes[..., BOX_WIDTH].abs() / cell,
        config.det_min_overlap,
    )
    radius = torch.clamp(torch.floor(torch.nan_to_num(radius, nan=0.0)), min=config.det_min_radius)
    sigma = (2 * radius + 1) / 6
    rr = torch.arange(hd, device=boxes.device, dtype=boxes.dtype)
    cc = torch.arange(wd, device=boxes.device, dtype=boxes.dtype)
    # The Gaussian is separable: two 1-D exponentials and an outer product (≈ 5× fewer exps).
    inv = -0.5 / sigma[..., None] ** 2
    g_row = torch.exp((rr - r0[..., None]) ** 2 * inv) * mask[..., None]  # (B, N, Hd)
    g_col = torch.exp((cc - c0[..., None]) ** 2 * inv)  # (B, N, Wd)
    g = g_row[..., :, None] * g_col[..., None, :]
    per_class = g[:, :, None] * (onehot & mask[..., None])[..., None, None]  # (B, N, K, Hd, Wd)
    heatmap = per_class.amax(dim=1) if boxes.shape[1] else per_class.sum(dim=1)
    yaw = boxes[..., BOX_YAW]
    return {
        "heatmap": heatmap,
        "index": torch.where(mask, r0 * wd + c0, torch.zeros_like(r0)).long(),
        "mask": mask,
        "size": boxes[..., [BOX_LENGTH, BOX_WIDTH]],
        "yaw": torch.stack([torch.sin(yaw), torch.cos(yaw)], dim=-1),
        "offset": torch.stack([row - r0, col - c0], dim=-1),
        "speed": boxes[..., [BOX_SPEED]],
    }


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss, normalised by the number of centres (≥ 1)."""
    pos = target >= 1.0
    log_p, log_not_p = F.logsigmoid(logits), F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    pos_loss = (log_p * (1 - p) ** FOCAL_ALPHA)[pos].sum()
    neg_w = (1 - target) ** FOCAL_BETA * p**FOCAL_ALPHA
    neg_loss = (log_not_p * neg_w)[~pos].sum()
    return -(pos_loss + neg_loss) / pos.sum().clamp(min=1)


def _at_centres(pred: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """(B, C, Hd, Wd) predictions at the (B, N) flat cells → (B, N, C)."""
    flat = pred.flatten(2)
    return torch.gather(flat, 2, index[:, None, :].expand(-1, flat.shape[1], -1)).transpose(1, 2)


def _masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean absolute error over the masked boxes (0 when there are none)."""
    err = (pred - target).abs() * mask[..., None]
    return err.sum() / (mask.sum() * pred.shape[-1]).clamp(min=1)


class TransFuserPlusLoss:
    """TransFuser+'s loss (module docstring): ``(outputs, labels) -> (total, terms)``.

    Args:
        config: Loss weights, detection parameters and penalties.
    """

    def __init__(self, config: TransFuserPlusConfig) -> None:
        self.config = config

    def _ce(self, logits: torch.Tensor, labels: Mapping[str, Any], key: str) -> torch.Tensor:
        target = label_tensor(labels, key, logits.device).long()
        if target.shape != (logits.shape[0], *logits.shape[2:]):
            raise ValueError(
                f"label {key!r} must have shape {(logits.shape[0], *logits.shape[2:])}, "
                f"got {tuple(target.shape)}"
            )
        return F.cross_entropy(logits, target)

    def detection_terms(
        self, outputs: Mapping[str, torch.Tensor], boxes: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """The five CenterNet terms (unweighted)."""
        heat = outputs["det_heatmap"]
        t = centernet_targets(boxes, self.config, tuple(heat.shape[-2:]))
        terms = {"det_heatmap": focal_loss(heat, t["heatmap"])}
        for key in ("size", "yaw", "offset", "speed"):
            pred = _at_centres(outputs[f"det_{key}"], t["index"])
            terms[f"det_{key}"] = _masked_l1(pred, t[key], t["mask"])
        return terms

    def __call__(
        self, outputs: Mapping[str, torch.Tensor], labels: Mapping[str, Any]
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """Compute the loss.

        Args:
            outputs: ``TransFuserPlus.forward`` output.
            labels: ``waypoints``, ``traffic_light``, ``stop_sign``, ``stop_line``,
                ``seg_front`` (B, H, W), ``seg_topdown`` (B, Hb, Wb), ``depth`` (B, H, W) [m],
                ``boxes`` (B, N, 7). Tensors or numpy arrays. The dense labels are read on every
                ``dense_stride``-th pixel / cell, the grid of the model's dense outputs.

        Returns:
            ``(total, terms)``: ``waypoint_l1``, the ``penalty_*`` values, ``depth``,
            ``seg_front``, ``seg_topdown``, ``det_heatmap``, ``det_size``, ``det_yaw``,
            ``det_offset``, ``det_speed``, ``traffic_light``, ``stop_sign`` (unweighted) and
            ``total``.
        """
        cfg = self.config
        total, terms = imitation_loss(outputs["waypoints"], labels, cfg)
        dev = outputs["waypoints"].device
        s = cfg.dense_stride
        dense = {k: dense_labels(label_tensor(labels, k, dev), s) for k in DENSE_LABELS}
        depth = dense["depth"].float() / cfg.depth_max
        parts = {
            "depth": (outputs["depth"] - depth.clamp(0.0, 1.0)).abs().mean(),
            "seg_front": self._ce(outputs["seg_front"], dense, "seg_front"),
            "seg_topdown": self._ce(outputs["seg_topdown"], dense, "seg_topdown"),
            **self.detection_terms(outputs, label_tensor(labels, "boxes", dev)),
            "traffic_light": F.cross_entropy(
                outputs["traffic_light"], label_tensor(labels, "traffic_light", dev).long()
            ),
            "stop_sign": F.cross_entropy(
                outputs["stop_sign"], label_tensor(labels, "stop_sign", dev).long()
            ),
        }
        for name, value in parts.items():
            total = total + getattr(cfg, AUX_WEIGHTS[name]) * value
            terms[name] = float(value.detach())
        terms["total"] = float(total.detach())
        return total, terms
