"""The model-kind registry: one entry per kind, read by training and checkpoints alike."""

from __future__ import annotations

import pytest

from pcsg_bench.agents import checkpoint
from pcsg_bench.agents.model_kinds import MODEL_KINDS, get_model_kind, kind_of_config
from pcsg_bench.agents.train_config import AGENT_KINDS, TrainConfig


@pytest.mark.parametrize("name", list(MODEL_KINDS))
def test_every_kind_builds_its_model_and_loss(name: str) -> None:
    kind = get_model_kind(name)
    config = kind.config_cls.small()
    assert kind_of_config(config) is kind and checkpoint.model_kind(config) == name
    assert isinstance(checkpoint.build_model(name, config), kind.model_cls)
    assert callable(kind.loss_cls(config))
    # A kind supports the no_csg ablation exactly when it has CSG decoders.
    assert ("no_csg" in kind.config_cls.ABLATIONS) == kind.has_csg


def test_training_and_checkpoints_share_the_registry() -> None:
    assert checkpoint.MODEL_KINDS is MODEL_KINDS and AGENT_KINDS == tuple(MODEL_KINDS)
    with pytest.raises(ValueError, match="unknown model kind 'transfuser'"):
        get_model_kind("transfuser")
    for name, kind in MODEL_KINDS.items():
        if not kind.has_csg:
            with pytest.raises(ValueError, match=f"{kind.title} has no CSG"):
                TrainConfig(data="d", out="o", agent=name, no_csg=True)
