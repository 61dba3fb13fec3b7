"""``DaggerConfig``: what each iteration's training takes over from the run that trained ``init``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from pcsg_bench.agents.pretrained import pretrained_checkpoint
from pcsg_bench.agents.train_config import TrainConfig
from pcsg_bench.expert.dagger import DaggerConfig


def _config(tmp_path: Path, recorded: dict | None) -> DaggerConfig:
    data = tmp_path / "data"
    data.mkdir()
    (data / "info.json").write_text("{}")  # DaggerConfig checks only that it is there
    init = tmp_path / "run" / "best"
    shutil.copytree(pretrained_checkpoint("pcsg-small"), init)
    if recorded is not None:
        (tmp_path / "run" / "train_config.json").write_text(json.dumps({"train": recorded}))
    return DaggerConfig(data=str(data), init=str(init), out=str(tmp_path / "dagger"))


def test_iterations_train_with_the_frame_weights_and_seed_of_inits_run(tmp_path: Path) -> None:
    recorded = {
        "turn_weight": 2.0,
        "start_weight": 3.0,
        "turn_threshold": 1.2,
        "seed": 7,
        "lr": 0.5,
    }
    cfg = _config(tmp_path, recorded)
    expected = {"turn_weight": 2.0, "start_weight": 3.0, "turn_threshold": 1.2, "seed": 7}
    assert cfg.inherited_training == expected
    train = cfg.train_config(1, str(tmp_path / "data"), cfg.init)
    assert (train.turn_weight, train.start_weight, train.turn_threshold) == (2.0, 3.0, 1.2)
    assert train.seed == 7  # a second training seed of rung 1 is one of the whole recipe
    assert train.lr == cfg.lr  # the rest is DAgger's own


def test_a_checkpoint_without_its_run_trains_with_the_defaults(tmp_path: Path) -> None:
    cfg = _config(tmp_path, None)
    assert cfg.inherited_training == {}
    train = cfg.train_config(1, str(tmp_path / "data"), cfg.init)
    default = TrainConfig(data="x", out="y")
    assert (train.turn_weight, train.start_weight) == (default.turn_weight, default.start_weight)
    assert train.seed == default.seed
