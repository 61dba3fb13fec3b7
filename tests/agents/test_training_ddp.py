"""DDP training: 2 gloo processes compute what one process computes on the same global batch.

The comparison is of float32 training runs, whose last bits depend on the order of every sum
(1 vs 2 threads, or 1 vs 2 processes). After the first AdamW steps that noise is not small per
element: Adam's update is about ``lr * sign(gradient)``, so an element whose gradient is noise
moves by ±lr either way. The weights are therefore compared as the training displacement:
``|w_ddp - w_one| / |w_one - w_init|`` over all parameters (L2 norms). Measured on this tiny
dataset: 0.074 between 1 and 2 threads of one process (the same maths), 0.074 for DDP, and 1.10
for DDP with per-rank batch-norm statistics (``sync_batch_norm=False``, which the test runs as
the control): :data:`DISPLACEMENT_TOL` separates the two. The exact maths of the parts are checked in float64
by test_sync_batch_norm.py and test_sharded_batches.py.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
import sys
from pathlib import Path

import pytest
import torch

from pcsg_bench.agents import training
from pcsg_bench.agents.ddp_launch import launch_local
from pcsg_bench.agents.distributed import rank_env
from pcsg_bench.agents.model_kinds import get_model_kind
from pcsg_bench.agents.train_config import build_model_config
from pcsg_bench.agents.training import TrainConfig, train
from pcsg_bench.cli import main
from tests.agents.test_training import write_tiny_dataset

#: Largest relative training displacement between DDP and one process (see the docstring).
DISPLACEMENT_TOL = 0.3
#: Relative tolerance of the epoch's mean training loss (float32 sums in another order).
LOSS_RTOL = 1e-4
#: P-CSG with uniform segmentation class weights: the weighted cross-entropy normalises by the
#: batch's total class weight, which each rank takes over its own share (see training.py).
UNIFORM = {"seg_class_weights": [1.0, 1.0, 1.0, 1.0]}
#: Operations that write (audit events, first argument the path).
WRITE_EVENTS = ("os.mkdir", "os.rename", "os.remove", "shutil.rmtree", "os.symlink")


_no_raise = contextlib.nullcontext


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # 3 x 5 training frames: with batch 4 the last batch has 3 frames, split 2 + 1 over 2 ranks.
    return write_tiny_dataset(
        tmp_path_factory.mktemp("ddp") / "data", episodes_per_town=3, frames=5
    )


def cfg(data: Path, out: Path, **kw) -> TrainConfig:
    base = dict(data=str(data), out=str(out), epochs=1, batch_size=4, progress=False, threads=1)
    return TrainConfig(**{**base, "model_overrides": UNIFORM, **kw})


def _audited_rank(config: TrainConfig) -> None:
    """A DDP rank that fails if it is not rank 0 and writes anything into the run directory."""
    out = str(Path(config.out).resolve())
    rank = rank_env().rank
    writes: list[str] = []

    def hook(event: str, args: tuple) -> None:
        if event == "open" and args and isinstance(args[0], str | Path):
            mode, flags = args[1], args[2] if len(args) > 2 else 0
            writing = (mode is not None and any(c in mode for c in "wax+")) or (
                mode is None and flags & 0o3  # O_WRONLY | O_RDWR
            )
            if writing and str(Path(args[0]).resolve()).startswith(out):
                writes.append(f"{event} {args[0]}")
        elif event in WRITE_EVENTS and args and str(Path(str(args[0])).resolve()).startswith(out):
            writes.append(f"{event} {args[0]}")

    if rank != 0:
        sys.addaudithook(hook)
    training._train_process(config)
    if writes:
        raise AssertionError(f"rank {rank} wrote into the run directory: {writes}")


@pytest.fixture(scope="module")
def runs(data: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One epoch in one process and in 2 DDP processes (rank 1 audited; and without syncing BN)."""
    root = tmp_path_factory.mktemp("runs")
    train(cfg(data, root / "one"))
    launch_local(_audited_rank, 2, (cfg(data, root / "two", ddp=2),))
    train(cfg(data, root / "local_bn", ddp=2, sync_batch_norm=False))
    return {"one": root / "one", "two": root / "two", "local_bn": root / "local_bn"}


def _init_weights(config: TrainConfig) -> dict[str, torch.Tensor]:
    torch.manual_seed(config.seed)
    return get_model_kind(config.agent).model_cls(build_model_config(config)).state_dict()


def displacement(a: Path, b: Path, init: dict[str, torch.Tensor]) -> float:
    """|w_a - w_b| / |w_a - w_init| over the parameters (running statistics apart)."""
    wa, wb = (torch.load(r / "last" / "model.pt", weights_only=True) for r in (a, b))
    assert wa.keys() == wb.keys() == init.keys()
    params = [k for k in wa if wa[k].is_floating_point() and "running_" not in k]
    diff = sum(float(((wa[k] - wb[k]).double() ** 2).sum()) for k in params)
    moved = sum(float(((wa[k] - init[k]).double() ** 2).sum()) for k in params)
    return (diff / moved) ** 0.5


def records(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]


def test_two_processes_equal_one_on_the_same_global_batch(runs: dict[str, Path]) -> None:
    one, two = runs["one"], runs["two"]
    init = _init_weights(cfg(Path("d"), Path("o")))
    assert displacement(one, two, init) < DISPLACEMENT_TOL
    # The comparison sees what unsynchronised batch norm (per-rank statistics) changes.
    assert displacement(one, runs["local_bn"], init) > 2 * DISPLACEMENT_TOL
    wa, wb = (torch.load(r / "last" / "model.pt", weights_only=True) for r in (one, two))
    for key in wa:
        if "running_" in key:  # batch-norm statistics of the global batch (synchronised)
            torch.testing.assert_close(wb[key], wa[key], rtol=0.05, atol=1e-3, msg=key)
        elif not wa[key].is_floating_point():
            assert torch.equal(wa[key], wb[key]), key  # num_batches_tracked: the same steps
    (ra,), (rb,) = records(one), records(two)
    assert (ra["world_size"], rb["world_size"]) == (1, 2)
    assert ra["train_samples"] == rb["train_samples"] == 15  # the 2 + 1 split kept every frame
    assert ra["val_samples"] == rb["val_samples"] == 15
    assert rb["train_loss"] == pytest.approx(ra["train_loss"], rel=LOSS_RTOL)
    assert rb["is_best"] and rb["train_samples_per_s"] > 0
    assert json.loads((two / "train_config.json").read_text())["world_size"] == 2
    state = torch.load(two / "training_state.pt", weights_only=True)
    assert state["world_size"] == 2 and state["epoch"] == 1


def test_resume_with_another_world_size_continues_the_run(
    runs: dict[str, Path], data: Path, tmp_path: Path
) -> None:
    # One process resumes the run of two; the reference is the run of one, resumed (which
    # equals an uninterrupted run bit for bit: test_training.py).
    for name in ("one", "two"):
        shutil.copytree(runs[name], tmp_path / name)
        train(cfg(data, tmp_path / name, epochs=2, resume=True))
    init = _init_weights(cfg(Path("d"), Path("o")))
    assert displacement(tmp_path / "one", tmp_path / "two", init) < DISPLACEMENT_TOL
    assert [r["world_size"] for r in records(tmp_path / "two")] == [2, 1]


@pytest.mark.slow  # ~12 s; the library DDP resume runs by default
def test_cli_trains_with_ddp_and_resumes_across_world_sizes(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "cli"
    argv = ["train", "--data", str(data), "--out", str(out), "--batch-size", "4"]
    argv += ["--threads", "1", "--no-progress"]
    assert main([*argv, "--epochs", "1"]) == 0  # one process
    assert main([*argv, "--epochs", "2", "--ddp", "2", "--resume"]) == 0  # two continue it
    assert f"best checkpoint: {out / 'best'}" in capsys.readouterr().out
    assert [r["world_size"] for r in records(out)] == [1, 2]
    assert [r["epoch"] for r in records(out)] == [1, 2]
    assert (out / "best" / "model.pt").is_file() and (out / "last" / "model.pt").is_file()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--ddp", "0"], "ddp must be an integer >= 1"),
        (["--ddp", "3"], "batch_size 4 .* divisible by ddp = 3"),
        (["--ddp", "2", "--device", "tpu"], "invalid choice"),
    ],
)
def test_bad_ddp_values_are_one_line_errors(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture, flags: list, message: str
) -> None:
    argv = ["train", "--data", str(data), "--out", str(tmp_path / "r"), "--batch-size", "4"]
    with pytest.raises(SystemExit) if "invalid" in message else _no_raise():
        assert main([*argv, *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not (tmp_path / "r").exists()


def test_ddp_under_torchrun_is_refused(
    data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    env = {
        "RANK": "0",
        "WORLD_SIZE": "2",
        "LOCAL_RANK": "0",
        "MASTER_ADDR": "h",
        "MASTER_PORT": "1",
    }
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    with pytest.raises(ValueError, match="started by torchrun"):
        train(cfg(data, tmp_path / "r", ddp=2))
