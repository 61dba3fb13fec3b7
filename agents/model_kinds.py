"""The trainable model kinds: one registry that training and checkpoints both read.

A kind's name is what ``pcsg-bench train --agent`` takes and what a checkpoint's ``config.json``
records under ``"kind"``; its :class:`ModelKind` says which classes build it and what it can do,
so no code branches on a kind's name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from torch import nn

from pcsg_bench.agents.interfuser import InterFuser, InterFuserConfig, InterFuserLoss
from pcsg_bench.agents.late_fusion import LateFusion, LateFusionConfig, LateFusionLoss
from pcsg_bench.agents.model_config import ModelConfig
from pcsg_bench.agents.pcsg.config import PCSGConfig
from pcsg_bench.agents.pcsg.loss import PCSGLoss
from pcsg_bench.agents.pcsg.model import PCSG
from pcsg_bench.agents.privileged import PrivilegedConfig, PrivilegedStudent
from pcsg_bench.agents.transfuser import (
    GeometricFusion,
    GeometricFusionConfig,
    TransFuser,
    TransFuserConfig,
    TransFuserLoss,
    TransFuserPlus,
    TransFuserPlusConfig,
    TransFuserPlusLoss,
)

__all__ = ["MODEL_KINDS", "ModelKind", "get_model_kind", "kind_of_config", "register_model_kind"]


@dataclass(frozen=True)
class ModelKind:
    """One trainable model kind.

    Attributes:
        name: Kind name in checkpoints and on the command line ("pcsg", "late_fusion").
        title: Name in messages ("P-CSG", "LateFusion").
        config_cls: Its config dataclass (a :class:`ModelConfig`, with the presets).
        model_cls: Its network, built as ``model_cls(config)``.
        loss_cls: Its training loss, ``loss_cls(config)(outputs, batch) -> (total, terms)``.
        has_csg: It has cross-semantics-generation decoders: the ``no_csg`` ablation switches
            them off, and while on they need the segmentation labels [bool].
        has_heads: It has traffic-light and stop-sign heads, whose accuracy validation
            reports [bool].
    """

    name: str
    title: str
    config_cls: type[ModelConfig]
    model_cls: type[nn.Module]
    loss_cls: Callable[[Any], Callable]
    has_csg: bool
    has_heads: bool


#: Kind name → kind, in the order the command line lists them.
MODEL_KINDS: dict[str, ModelKind] = {
    kind.name: kind
    for kind in (
        ModelKind("pcsg", "P-CSG", PCSGConfig, PCSG, PCSGLoss, has_csg=True, has_heads=True),
        ModelKind(
            "late_fusion",
            "LateFusion",
            LateFusionConfig,
            LateFusion,
            LateFusionLoss,
            has_csg=False,
            has_heads=False,
        ),
        ModelKind(
            "transfuser",
            "TransFuser",
            TransFuserConfig,
            TransFuser,
            TransFuserLoss,
            has_csg=False,
            has_heads=False,
        ),
        ModelKind(
            "geometric_fusion",
            "Geometric Fusion",
            GeometricFusionConfig,
            GeometricFusion,
            TransFuserLoss,
            has_csg=False,
            has_heads=False,
        ),
        ModelKind(
            "transfuser_plus",
            "TransFuser+",
            TransFuserPlusConfig,
            TransFuserPlus,
            TransFuserPlusLoss,
            has_csg=False,
            has_heads=True,
        ),
        ModelKind(
            "privileged",
            "Privileged student",
            PrivilegedConfig,
            PrivilegedStudent,
            LateFusionLoss,  # the same objective: L1 waypoints (+ optional penalties)
            has_csg=False,
            has_heads=False,
        ),
        ModelKind(
            "interfuser",
            "InterFuser",
            InterFuserConfig,
            InterFuser,
            InterFuserLoss,
            has_csg=False,
            has_heads=True,
        ),
    )
}


def register_model_kind(kind: ModelKind) -> None:
    """Make a new model kind trainable (``pcsg-bench train --agent NAME``) and loadable.

    Raises:
        ValueError: A kind of that name exists.
    """
    if kind.name in MODEL_KINDS:
        raise ValueError(f"a model kind named {kind.name!r} is already registered")
    MODEL_KINDS[kind.name] = kind


def get_model_kind(name: str) -> ModelKind:
    """The kind called ``name``.

    Raises:
        ValueError: For an unknown name (the message lists the valid ones).
    """
    if name not in MODEL_KINDS:
        raise ValueError(f"unknown model kind {name!r}; valid: {sorted(MODEL_KINDS)}")
    return MODEL_KINDS[name]


def kind_of_config(config: Any) -> ModelKind:
    """The kind whose config class ``config`` is an instance of.

    Raises:
        ValueError: For an unsupported config type.
    """
    # The exact class first: a kind's config may subclass another's (TransFuser+ ⊂ TransFuser).
    for kind in MODEL_KINDS.values():
        if type(config) is kind.config_cls:
            return kind
    for kind in MODEL_KINDS.values():
        if isinstance(config, kind.config_cls):
            return kind
    raise ValueError(
        f"unsupported config type {type(config).__name__}; "
        f"known: {[k.config_cls.__name__ for k in MODEL_KINDS.values()]}"
    )
