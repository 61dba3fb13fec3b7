"""The reproduction's rows: every table row of the paper, each with the paper's numbers."""

import pytest

from pcsg_bench.agents.train_config import TrainConfig
from pcsg_bench.leaderboard.report import PAPER_COLUMNS
from pcsg_bench.reproduce.models import REPRO_MODELS, TABLES, select_models
from pcsg_bench.reproduce.paper import PAPER_TABLE_I, PAPER_TABLE_II, PAPER_TABLE_III
from pcsg_bench.reproduce.protocol import PROTOCOLS, get_protocol


def test_the_tables_have_the_papers_rows_in_order():
    assert [m.name for m in TABLES["I"]] == list(PAPER_TABLE_I)
    assert [m.name for m in TABLES["II"]] == list(PAPER_TABLE_II)
    assert [m.name for m in TABLES["III"]] == ["pcsg", "transfuser_plus", "interfuser"]
    assert set(PAPER_TABLE_III) == {"pcsg", "transfuser_plus", "interfuser"}
    assert len(REPRO_MODELS) == 14 and len({m.name for m in REPRO_MODELS}) == 14
    for row in [*PAPER_TABLE_I.values(), *PAPER_TABLE_II.values()]:
        assert len(row.values) == len(PAPER_COLUMNS)
    assert PAPER_TABLE_I["pcsg"].values[0] == (56.38, 4.18)  # DS of the paper's best model
    assert PAPER_TABLE_II["no_csg"].values[0] == (42.77, 7.78)


def test_every_model_is_a_valid_training_run():
    for model in REPRO_MODELS:
        config = TrainConfig(data="d", out="o", agent=model.agent, **model.switches)
        for key, value in model.switches.items():
            assert getattr(config, key) == value
    lambdas = {m.name: m.switches for m in TABLES["II"] if m.name.startswith("lambda")}
    assert lambdas["lambda_red_0.3"] == {"lambda_red": 0.3}
    assert lambdas["lambda_speed_0.005"] == {"lambda_speed": 0.005}


def test_unknown_models_and_protocols_are_named():
    assert [m.name for m in select_models(["no_csg", "pcsg"])] == ["pcsg", "no_csg"]
    with pytest.raises(ValueError, match=r"unknown model\(s\) \['pcgs'\]"):
        select_models(["pcgs"])
    with pytest.raises(ValueError, match="unknown protocol 'cpx'"):
        get_protocol("cpx")
    assert set(PROTOCOLS) == {"cpu", "gpu", "smoke"}
