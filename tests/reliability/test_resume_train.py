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
