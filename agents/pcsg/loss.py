r"""P-CSG training objective (paper eqs. "new-designed objective" and the Lagrangian).

.. math::
    \mathcal{L} = \omega_{wp} L_1(w, w^{gt}) + \omega_f CE_f + \omega_{td} CE_{td} + \omega_l CE_l
      + \omega_s CE_s + \omega_a L_2(f^{rgb}_{sh}, f^{lidar}_{sh})
      + \lambda_1 P_{tl} + \lambda_2 P_{sp} + \lambda_3 P_{ss}

λ numbering as in the paper's ablation table: λ1 red light, λ2 speed, λ3 stop sign (the
Lagrangian's text lists them in another order; the config names them ``lambda_red``,
``lambda_speed``, ``lambda_stop`` to avoid the ambiguity). With ``csg`` off the segmentation and
alignment terms do not exist. Penalties are always reported (useful to compare ablations); a
penalty with λ = 0 is computed without gradient and not added to the total. With the optional
brake head (not in the paper) the total also has ``w_brake`` × its binary cross-entropy
(:mod:`pcsg_bench.agents.brake_head`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from pcsg_bench.agents.brake_head import brake_loss
from pcsg_bench.agents.dense_grid import dense_labels
from pcsg_bench.agents.pcsg.config import PCSGConfig
from pcsg_bench.agents.pcsg.penalties import PenaltyConfig, compute_penalties, red_light_penalty

#: Optional batch entry (B,) weighting each frame's waypoint L1 (the training run's turn weighting,
#: :mod:`pcsg_bench.agents.turn_frames`); absent = every frame weighs 1.
WAYPOINT_WEIGHT = "waypoint_weight"

#: Names of the reported terms (``total`` is the weighted sum actually optimised).
TERM_NAMES = (
    "waypoint_l1",
    "seg_front",
    "seg_topdown",
    "traffic_light",
    "stop_sign",
    "align",
    "penalty_red_light",
    "penalty_stop_sign",
    "penalty_speed",
    "brake",
    "total",
)


def label_tensor(labels: Mapping[str, Any], key: str, device: torch.device) -> torch.Tensor:
    """``labels[key]`` as a tensor on ``device`` (numpy accepted); KeyError naming a missing key."""
    if key not in labels:
        raise KeyError(f"loss needs label {key!r}; labels have {sorted(labels)}")
    v = labels[key]
    if isinstance(v, np.ndarray):
        v = torch.from_numpy(v)
    return torch.as_tensor(v).to(device)


def waypoint_l1_loss(
    pred: torch.Tensor,
    target: torch.Tensor,
    reduction: str = "mean",
    weights: torch.Tensor | None = None,
) -> torch.Tensor:
    r"""L1 waypoint loss.

    Args:
        pred: (B, T, 2) predicted waypoints [m].
        target: (B, T, 2) expert waypoints [m].
        reduction: "mean" = mean absolute error over all elements; "sum" = the paper's
            :math:`\sum_t \lVert w_t - w_t^{gt} \rVert_1` per frame, averaged over the batch.
        weights: Optional (B,) frame weights >= 0 multiplying each frame's error before the
            batch mean, :math:`\frac{1}{B} \sum_i q_i e_i` (None = all 1). Training normalises
            them to mean 1 over the global batch (:func:`~pcsg_bench.agents.turn_frames.waypoint_weights`),
            which makes this the weighted mean there, under DDP too.

    Returns:
        Scalar loss [m].
    """
    if pred.shape != target.shape:
        raise ValueError(
            f"waypoint label shape {tuple(target.shape)} != prediction {tuple(pred.shape)}"
        )
    if reduction not in ("mean", "sum"):
        raise ValueError(f"waypoint L1 reduction must be 'mean' or 'sum', got {reduction!r}")
    err = (pred - target.to(pred.dtype)).abs()
    if weights is None:
        return err.mean() if reduction == "mean" else err.sum(dim=(1, 2)).mean()
    per_frame = err.mean(dim=(1, 2)) if reduction == "mean" else err.sum(dim=(1, 2))
    q = weights.to(per_frame.device, per_frame.dtype).reshape(-1)
    if q.shape[0] != per_frame.shape[0]:
        raise ValueError(f"{q.shape[0]} waypoint weights for a batch of {per_frame.shape[0]}")
    return (q * per_frame).mean()


def frame_weights(labels: Mapping[str, Any], device: torch.device) -> torch.Tensor | None:
    """The batch's :data:`WAYPOINT_WEIGHT` entry as a tensor, or None when it has none."""
    return label_tensor(labels, WAYPOINT_WEIGHT, device) if WAYPOINT_WEIGHT in labels else None


def stand_still_targets(
    target: torch.Tensor, labels: Mapping[str, Any], penalty: PenaltyConfig
) -> torch.Tensor:
    """Release option: replace the waypoint target by (0, 0)s on red-light frames where the
    expert's own waypoints cross the stop line (the expert ran the light)."""
    dev = target.device
    gt_pen = red_light_penalty(
        target,
        label_tensor(labels, "traffic_light", dev),
        label_tensor(labels, "stop_line", dev),
        weights=penalty.red_light_weights,
        penalised_states=penalty.red_light_states,
        offset=penalty.red_light_offset,
        reduction="none",
    )
    ran_light = (gt_pen > 0)[:, None, None]
    return torch.where(ran_light, torch.zeros_like(target), target)


def penalty_loss(
    waypoints: torch.Tensor,
    labels: Mapping[str, Any],
    penalty: PenaltyConfig,
    lambda_red: float,
    lambda_speed: float,
    lambda_stop: float,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Weighted sum of the three penalties and their (unweighted) values.

    Penalties whose λ is 0 are evaluated without gradient, for reporting only.

    Returns:
        ``(weighted_sum, {"penalty_red_light", "penalty_stop_sign", "penalty_speed"})``.
    """
    dev = waypoints.device
    keys = ("traffic_light", "stop_line", "stop_sign", "waypoints")
    lab = {k: label_tensor(labels, k, dev) for k in keys if k in labels or k != "waypoints"}
    lambdas = {"red_light": lambda_red, "speed": lambda_speed, "stop_sign": lambda_stop}
    if any(v > 0 for v in lambdas.values()):
        pens = compute_penalties(waypoints, lab, penalty)
    else:
        with torch.no_grad():
            pens = compute_penalties(waypoints, lab, penalty)
    total = waypoints.new_zeros(())
    for name, value in pens.items():
        if lambdas[name] > 0:
            total = total + lambdas[name] * value
    return total, {f"penalty_{k}": float(v.detach()) for k, v in pens.items()}


def imitation_loss(
    pred: torch.Tensor, labels: Mapping[str, Any], config: Any
) -> tuple[torch.Tensor, dict[str, float]]:
    """L1 waypoint loss plus the optional penalties: the objective of the pure-imitation baselines.

    LateFusion and the TransFuser family train with it (TransFuser+ adds its auxiliary terms).
    The penalties are added when any λ is > 0 (their labels are then required) and reported
    whenever their labels are present.

    Args:
        pred: (B, T, 2) predicted waypoints [m].
        labels: ``waypoints`` (B, T, 2) and, for the penalties, ``traffic_light``,
            ``stop_sign``, ``stop_line``.
        config: A model config with ``w_waypoints``, ``waypoint_l1``, ``lambda_red``,
            ``lambda_speed``, ``lambda_stop`` and ``penalty``.

    Returns:
        ``(total, terms)`` with ``waypoint_l1`` (mean absolute error [m]) and the three
        ``penalty_*`` values when their labels are present (``total`` is not in ``terms``).

    Raises:
        KeyError: A penalty is on but its labels are missing.
    """
    target = label_tensor(labels, "waypoints", pred.device)
    weights = frame_weights(labels, pred.device)
    total = config.w_waypoints * waypoint_l1_loss(pred, target, config.waypoint_l1, weights)
    terms = {"waypoint_l1": float((pred - target).abs().mean().detach())}
    have_penalty_labels = all(k in labels for k in ("traffic_light", "stop_sign", "stop_line"))
    lambdas = (config.lambda_red, config.lambda_speed, config.lambda_stop)
    if any(v > 0 for v in lambdas) and not have_penalty_labels:
        raise KeyError(
            "penalties are on but labels lack traffic_light/stop_sign/stop_line; "
            f"labels have {sorted(labels)}"
        )
    if have_penalty_labels:
        pen, pen_terms = penalty_loss(pred, labels, config.penalty, *lambdas)
        total = total + pen
        terms.update(pen_terms)
    return total, terms


class PCSGLoss:
    """The full P-CSG loss as a callable ``(outputs, labels) -> (total, terms)``.

    Args:
        config: Loss weights, class weights and penalty parameters (``PCSGConfig``).
    """

    def __init__(self, config: PCSGConfig) -> None:
        self.config = config

    def _seg_ce(self, logits: torch.Tensor, target: torch.Tensor, name: str) -> torch.Tensor:
        target = dense_labels(target, self.config.dense_stride)
        if target.shape != (logits.shape[0], *logits.shape[2:]):
            raise ValueError(
                f"label {name!r} must have shape {(logits.shape[0], *logits.shape[2:])}, "
                f"got {tuple(target.shape)}"
            )
        w = torch.tensor(self.config.seg_class_weights, dtype=logits.dtype, device=logits.device)
        return F.cross_entropy(logits, target.long(), weight=w)

    def __call__(
        self, outputs: Mapping[str, torch.Tensor], labels: Mapping[str, Any]
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """Compute the loss.

        Args:
            outputs: ``PCSG.forward`` output.
            labels: labels of ``docs/contracts.md`` batched: ``waypoints`` (B, T, 2), ``traffic_light`` (B,),
                ``stop_sign`` (B,), ``stop_line`` (B, 2, 2) (NaN rows when none), with csg
                ``seg_front`` (B, H, W), ``seg_topdown`` (B, Hb, Wb), and with the brake head
                ``hazards`` (B, 4), ``control`` (B, 3). Tensors or numpy arrays.

        Returns:
            ``(total, terms)``: the scalar to back-propagate and a dict of named float terms
            (unweighted; ``waypoint_l1`` is always the mean absolute error in metres).

        Raises:
            KeyError: A needed output or label is missing (named).
            ValueError: A label's shape does not match the prediction.
        """
        cfg = self.config
        if "waypoints" not in outputs:
            raise KeyError(f"outputs need 'waypoints'; got {sorted(outputs)}")
        pred = outputs["waypoints"]
        dev = pred.device
        target = label_tensor(labels, "waypoints", dev).to(pred.dtype)
        if cfg.red_light_stop_target:
            target = stand_still_targets(target, labels, cfg.penalty)
        wp = waypoint_l1_loss(pred, target, cfg.waypoint_l1, frame_weights(labels, dev))
        terms: dict[str, float] = {"waypoint_l1": float((pred - target).abs().mean().detach())}
        total = cfg.w_waypoints * wp

        light = F.cross_entropy(
            outputs["traffic_light"], label_tensor(labels, "traffic_light", dev).long()
        )
        stop = F.cross_entropy(outputs["stop_sign"], label_tensor(labels, "stop_sign", dev).long())
        total = total + cfg.w_light * light + cfg.w_stop * stop
        terms["traffic_light"], terms["stop_sign"] = float(light.detach()), float(stop.detach())

        if cfg.csg:
            for key in ("seg_front", "seg_topdown", "rgb_shared", "lidar_shared"):
                if key not in outputs:
                    raise KeyError(f"csg is on but outputs lack {key!r}")
            front = self._seg_ce(
                outputs["seg_front"], label_tensor(labels, "seg_front", dev), "seg_front"
            )
            top = self._seg_ce(
                outputs["seg_topdown"], label_tensor(labels, "seg_topdown", dev), "seg_topdown"
            )
            align = F.mse_loss(outputs["rgb_shared"], outputs["lidar_shared"])
            total = total + cfg.w_front * front + cfg.w_topdown * top + cfg.w_align * align
            terms["seg_front"], terms["seg_topdown"] = float(front.detach()), float(top.detach())
            terms["align"] = float(align.detach())

        pen, pen_terms = penalty_loss(
            pred, labels, cfg.penalty, cfg.lambda_red, cfg.lambda_speed, cfg.lambda_stop
        )
        total = total + pen
        terms.update(pen_terms)
        if cfg.brake_head:
            if "brake" not in outputs:
                raise KeyError("the brake head is on but outputs lack 'brake'")
            brake = brake_loss(outputs["brake"], labels)
            total = total + cfg.w_brake * brake
            terms["brake"] = float(brake.detach())
        terms["total"] = float(total.detach())
        return total, terms
