"""The training-run config: validation, (de)serialisation, and the model config it builds."""

from __future__ import annotations

from pathlib import Path

import pytest

from pcsg_bench.agents.train_config import TrainConfig, build_model_config


def cfg(data: Path, out: Path, **kw) -> TrainConfig:
    return TrainConfig(data=str(data), out=str(out), epochs=1, progress=False, **kw)


def test_build_model_config_defaults_and_overrides(tmp_path: Path) -> None:
    c = build_model_config(cfg(tmp_path, tmp_path / "o"))
    assert (c.lambda_red, c.lambda_speed, c.lambda_stop) == (0.5, 0.01, 0.5)
    c = build_model_config(cfg(tmp_path, tmp_path / "o", model_overrides={"waypoint_l1": "sum"}))
    assert c.waypoint_l1 == "sum"
    with pytest.raises(ValueError, match="nonsense"):
        build_model_config(cfg(tmp_path, tmp_path / "o", model_overrides={"nonsense": 1}))
    lf = build_model_config(cfg(tmp_path, tmp_path / "o", agent="late_fusion", lambda_red=0.2))
    assert (lf.lambda_red, lf.lambda_speed) == (0.2, 0.0)


def test_measurements_reach_the_models_that_have_the_choice(tmp_path: Path) -> None:
    assert build_model_config(cfg(tmp_path, tmp_path / "o")).measurements == "speed"
    assert (
        build_model_config(cfg(tmp_path, tmp_path / "o", measurements="none")).measurements
        == "none"
    )
    priv = cfg(tmp_path, tmp_path / "o", agent="privileged", measurements="none")
    assert build_model_config(priv).measurements == "none"
    with pytest.raises(ValueError, match="late_fusion agent has no measurements"):
        cfg(tmp_path, tmp_path / "o", agent="late_fusion", measurements="none")
    with pytest.raises(ValueError, match="measurements must be"):
        cfg(tmp_path, tmp_path / "o", measurements="controls")


def test_train_config_validation() -> None:
    with pytest.raises(ValueError, match="agent"):
        TrainConfig(data="d", out="o", agent="no_such_kind")
    with pytest.raises(ValueError, match="epochs"):
        TrainConfig(data="d", out="o", epochs=0)
    with pytest.raises(ValueError, match="no_penalty"):
        TrainConfig(data="d", out="o", no_penalty=True, lambda_red=0.5)
    with pytest.raises(ValueError, match="no_csg"):
        TrainConfig(data="d", out="o", agent="late_fusion", no_csg=True)
    with pytest.raises(ValueError, match="lr"):
        TrainConfig(data="d", out="o", lr=float("nan"))
    with pytest.raises(ValueError, match="string"):
        TrainConfig(data="d", out="o", val_towns="town01-like")
    c = TrainConfig(data="d", out="o", val_towns=["a", "b"])
    assert c.val_towns == ("a", "b") and TrainConfig.from_dict(c.to_dict()) == c
