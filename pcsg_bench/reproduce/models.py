"""The models of the paper's Tables I–III, as ``pcsg-bench train`` runs on one dataset.

Every model is a model kind plus the switches of its ablation (:class:`ReproModel`); all share
the protocol's budget (epochs, batch, learning rate, seed), so a difference between two rows is
the model's alone. Table I holds the baselines, Table II P-CSG's ablations (one λ changed at a
time from the defaults 0.5 / 0.01 / 0.5, "No CSG" and "No penalty"), Table III the efficiency of
P-CSG, InterFuser and TransFuser+.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["REPRO_MODELS", "TABLES", "ReproModel", "select_models"]


@dataclass(frozen=True)
class ReproModel:
    """One trained row.

    Attributes:
        name: Its name in the output folder and the tables (``pcsg``, ``lambda_red_0.3``).
        title: The row's title as the paper prints it.
        agent: Model kind (``TrainConfig.agent``), also the evaluated agent.
        switches: ``TrainConfig`` fields of its ablation (``no_csg``, ``lambda_red``, ...).
        tables: The tables it is a row of (``I``, ``II``, ``III``).
    """

    name: str
    title: str
    agent: str
    switches: Mapping[str, Any] = field(default_factory=dict)
    tables: tuple[str, ...] = ()


def _lambda(field_name: str, symbol: str, value: float) -> ReproModel:
    return ReproModel(
        f"{field_name}_{value:g}", f"λ{symbol} = {value:g}", "pcsg", {field_name: value}, ("II",)
    )


#: Every model of the three tables, in the paper's row order (Table I, then Table II's own).
REPRO_MODELS: tuple[ReproModel, ...] = (
    ReproModel("pcsg", "P-CSG (ours)", "pcsg", tables=("I", "II", "III")),
    ReproModel("transfuser", "TransFuser", "transfuser", tables=("I",)),
    ReproModel("transfuser_plus", "TransFuser+", "transfuser_plus", tables=("I", "III")),
    ReproModel("interfuser", "InterFuser", "interfuser", tables=("I", "III")),
    ReproModel("geometric_fusion", "Geometric Fusion", "geometric_fusion", tables=("I",)),
    ReproModel("late_fusion", "LateFusion", "late_fusion", tables=("I",)),
    ReproModel("no_csg", "No CSG", "pcsg", {"no_csg": True}, ("II",)),
    ReproModel("no_penalty", "No penalty", "pcsg", {"no_penalty": True}, ("II",)),
    _lambda("lambda_red", "1", 0.3),
    _lambda("lambda_red", "1", 0.7),
    _lambda("lambda_speed", "2", 0.005),
    _lambda("lambda_speed", "2", 0.05),
    _lambda("lambda_stop", "3", 0.3),
    _lambda("lambda_stop", "3", 0.7),
)

#: The tables and their models, in row order.
TABLES = {t: tuple(m for m in REPRO_MODELS if t in m.tables) for t in ("I", "II", "III")}


def select_models(names: list[str] | tuple[str, ...] | None) -> tuple[ReproModel, ...]:
    """The models named (all without names), in :data:`REPRO_MODELS` order.

    Raises:
        ValueError: A name is not a reproduction model (the valid names listed).
    """
    if not names:
        return REPRO_MODELS
    known = {m.name for m in REPRO_MODELS}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown model(s) {unknown}; the models: {sorted(known)}")
    return tuple(m for m in REPRO_MODELS if m.name in names)
