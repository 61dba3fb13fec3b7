"""The shared base of the model configs: presets, ablations, (de)serialisation, validation."""

from __future__ import annotations

import json

import pytest

from pcsg_bench.agents.late_fusion import LateFusionConfig
from pcsg_bench.agents.model_config import MODEL_PRESETS
from pcsg_bench.agents.pcsg.config import PCSGConfig
from pcsg_bench.agents.pcsg.penalties import PenaltyConfig

CONFIGS = [PCSGConfig, LateFusionConfig]


@pytest.mark.parametrize("cls", CONFIGS)
def test_presets_by_name(cls) -> None:
    assert cls.preset("small") == cls.small() and cls.preset("paper") == cls.paper() == cls()
    assert cls.small().sensor_preset == "small" and cls.paper().sensor_preset == "paper"
    assert cls.preset("small", gru_hidden=32).gru_hidden == 32
    assert set(MODEL_PRESETS) == {"small", "paper"}
    with pytest.raises(ValueError, match="unknown model preset"):
        cls.preset("huge")


@pytest.mark.parametrize("cls", CONFIGS)
def test_round_trips_and_unknown_keys(cls) -> None:
    cfg = cls.small(penalty=PenaltyConfig.release())
    assert cls.from_json(cfg.to_json()) == cfg
    assert cls.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match=rf"unknown {cls.__name__} fields \['colour'\]"):
        cls.from_dict({"colour": "red"})


@pytest.mark.parametrize("cls", CONFIGS)
def test_no_penalty_ablation_and_shared_checks(cls) -> None:
    nop = cls.small().ablation("no_penalty")
    assert (nop.lambda_red, nop.lambda_speed, nop.lambda_stop) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="unknown ablation"):
        cls.small().ablation("no_brain")
    for bad, match in [
        ({"rgb_depth": 50}, f"{cls.__name__}.rgb_depth must be 18 or 34"),
        ({"gru_hidden": 0}, f"{cls.__name__}.gru_hidden must be >= 1"),
        ({"waypoint_l1": "max"}, f"{cls.__name__}.waypoint_l1 must be 'mean' or 'sum'"),
        ({"lambda_red": -1.0}, f"{cls.__name__}.lambda_red must be finite and >= 0"),
        ({"penalty": 3}, f"{cls.__name__}.penalty must be a PenaltyConfig"),
        ({"num_waypoints": 3}, "red_light_weights"),
    ]:
        with pytest.raises(ValueError, match=match):
            cls.small(**bad)


def test_penalty_config_round_trip() -> None:
    cfg = PenaltyConfig.release()
    assert PenaltyConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match="unknown PenaltyConfig fields"):
        PenaltyConfig.from_dict({"eps": 1.0})
