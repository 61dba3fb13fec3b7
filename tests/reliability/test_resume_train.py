"""``train --resume`` of a run killed in its first epoch restarts it cleanly (same weights)."""

from pathlib import Path

import pytest

import pcsg_bench.agents.training as training
from pcsg_bench.agents.training import STATE_FILE, TRAIN_CONFIG_FILE, train
from pcsg_bench.core.locks import OutputLockedError, output_lock
from tests.agents.test_training import assert_same_weights, cfg, write_tiny_dataset


class _Killed(Exception):
    pass


def test_a_run_killed_in_epoch_one_restarts_on_resume(tmp_path: Path, monkeypatch) -> None:
    data = write_tiny_dataset(tmp_path / "tiny")
    full = tmp_path / "full"
    train(cfg(data, full, agent="late_fusion"))
    part = tmp_path / "part"

    def killed(*_args, **_kw):
        raise _Killed

    with monkeypatch.context() as m:
        m.setattr(training, "_train_epoch", killed)
        with pytest.raises(_Killed):
            train(cfg(data, part, agent="late_fusion"))
    assert (part / TRAIN_CONFIG_FILE).is_file() and not (part / STATE_FILE).exists()
    with pytest.raises(ValueError, match="the config differs in"):
        train(cfg(data, part, agent="late_fusion", lr=1e-3, resume=True))
    with output_lock(part, "test"), pytest.raises(OutputLockedError, match=str(part)):
        train(cfg(data, part, agent="late_fusion", resume=True))
    train(cfg(data, part, agent="late_fusion", resume=True))
    assert_same_weights(full / "last", part / "last")


def test_a_field_added_after_the_run_started_compares_as_its_default(tmp_path: Path) -> None:
    """A run recorded by an older version (no ``eval_*`` fields yet) resumes unchanged."""
    new = cfg(tmp_path / "data", tmp_path / "run", agent="late_fusion").to_dict()
    old = {k: v for k, v in new.items() if not k.startswith("eval_")}
    assert training._config_differences(old, new) == []
    changed = {**new, "eval_every": 2}
    assert training._config_differences(old, changed) == ["eval_every (run has 0, now 2)"]
