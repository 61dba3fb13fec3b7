"""Training loop: smoke run outputs, exact resume, determinism, ablation switches, clear errors."""

from __future__ import annotations

import itertools
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from pcsg_bench.agents.checkpoint import load_checkpoint, read_checkpoint_config
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.training import (
    METRIC_KEYS,
    EpisodePoolSampler,
    TrainConfig,
    default_val_towns,
    precision_forward,
    train,
)
from pcsg_bench.dataset import DatasetError, DatasetWriter, dataset_features

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def write_tiny_dataset(
    root: Path,
    towns: tuple[str, ...] = ("town01-like", "town02-like"),
    episodes_per_town: int = 2,
    frames: int = 8,
    preset: str = "small",
    seed: int = 0,
) -> Path:
    """A finalized dataset of synthetic frames (``synthetic_batch``) that follows the schema."""
    schema = dataset_features(preset)
    gen = torch.Generator().manual_seed(seed)
    with DatasetWriter(
        root, env_id="PCSGUrban-v0", sensor_preset=preset, expert_version="synthetic-1"
    ) as writer:
        for t, town in enumerate(towns):
            for k in range(episodes_per_town):
                obs, labels = synthetic_batch(preset, frames, gen)
                arrays = {**{n: v.numpy() for n, v in obs.items()}}
                arrays.update({n: v.numpy() for n, v in labels.items()})
                arrays["control"] = np.tile(np.float32([0.0, 0.5, 0.0]), (frames, 1))
                arrays["hazards"] = np.zeros((frames, 4), np.uint8)
                arrays["pose"] = np.zeros((frames, 3), np.float32)
                data = {n: arrays[n].astype(spec.np_dtype) for n, spec in schema.items()}
                meta = {
                    "town": town,
                    "route": f"{town}/{k}",
                    "seed": 100 * t + k,
                    "infractions": {},
                }
                writer.write_episode(f"{town}-{k:03d}", data, meta)
        writer.finalize()
    return root


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_dataset(tmp_path_factory.mktemp("data") / "tiny")


def cfg(data: Path, out: Path, **kw) -> TrainConfig:
    base = dict(data=str(data), out=str(out), epochs=1, batch_size=4, progress=False, threads=1)
    base.update(kw)
    return TrainConfig(**base)


def weights(ckpt: Path) -> dict[str, torch.Tensor]:
    return torch.load(ckpt / "model.pt", weights_only=True)


def assert_same_weights(a: Path, b: Path) -> None:
    wa, wb = weights(a), weights(b)
    assert wa.keys() == wb.keys()
    for k in wa:
        assert torch.equal(wa[k], wb[k]), k


def test_smoke_run_writes_checkpoints_metrics_and_plot(tiny_data: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    best = train(cfg(tiny_data, run))
    assert best == run / "best"
    for d in ("best", "last"):
        _, mcfg, meta = load_checkpoint(run / d)
        assert mcfg.sensor_preset == "small" and mcfg.csg and meta["epoch"] == 1
        assert meta["val_towns"] == ["town02-like"] and meta["train_towns"] == ["town01-like"]
    lines = (run / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    assert set(rec) == set(METRIC_KEYS)
    # Default split: the last town alphabetically (town02-like, 2 x 8 frames) validates.
    assert rec["epoch"] == 1 and rec["train_samples"] == 16 and rec["val_samples"] == 16
    assert 0.0 <= rec["val_light_accuracy"] <= 1.0 and 0.0 <= rec["val_stop_accuracy"] <= 1.0
    for key in ("val_light_red_recall", "val_light_green_recall"):
        assert rec[key] is None or 0.0 <= rec[key] <= 1.0
    for key in ("val_penalty_red_light", "val_penalty_stop_sign", "val_penalty_speed"):
        assert rec[key] >= 0.0
    assert rec["val_waypoint_l1"] > 0 and rec["is_best"] and rec["best_value"] == rec["val_loss"]
    # The L1 split into turning and straight frames averages back to the whole L1.
    n_turn = rec["val_turn_frames"]
    parts = [(rec["val_waypoint_l1_turn"], n_turn), (rec["val_waypoint_l1_straight"], 16 - n_turn)]
    whole = sum(v * n for v, n in parts if n) / 16
    assert whole == pytest.approx(rec["val_waypoint_l1"], rel=1e-5)
    assert set(rec["val_terms"]) >= {"seg_front", "seg_topdown", "align", "traffic_light"}
    assert (run / "loss_curve.png").read_bytes()[:8] == PNG_MAGIC
    assert list((run / "tb").glob("events.out.tfevents.*"))  # TensorBoard beside metrics.jsonl
    saved = json.loads((run / "train_config.json").read_text())
    assert saved["split"]["val_episodes"] == ["town02-like-000", "town02-like-001"]
    assert not list(run.rglob("*.tmp"))  # atomic writes leave no temporaries


def test_resume_equals_uninterrupted_run(tiny_data: Path, tmp_path: Path) -> None:
    full = tmp_path / "full"
    train(cfg(tiny_data, full, epochs=3))
    part = tmp_path / "part"
    train(cfg(tiny_data, part, epochs=1))
    with pytest.raises(ValueError, match="already holds a training run"):
        train(cfg(tiny_data, part, epochs=3))
    train(cfg(tiny_data, part, epochs=3, resume=True))
    assert_same_weights(full / "last", part / "last")
    assert_same_weights(full / "best", part / "best")
    strip = ("train_time_s", "train_samples_per_s")
    hist = [
        [{k: v for k, v in json.loads(line).items() if k not in strip} for line in lines]
        for lines in ((r / "metrics.jsonl").read_text().splitlines() for r in (full, part))
    ]
    assert len(hist[0]) == 3 and hist[0] == hist[1]
    a, b = (torch.load(r / "training_state.pt", weights_only=True) for r in (full, part))
    assert a["epoch"] == b["epoch"] == 3
    for pa, pb in zip(
        a["optimizer"]["state"].values(), b["optimizer"]["state"].values(), strict=True
    ):
        assert torch.equal(pa["exp_avg"], pb["exp_avg"])
    # A resume with a changed hyper-parameter is refused, naming it.
    with pytest.raises(ValueError, match="lr"):
        train(cfg(tiny_data, part, epochs=4, lr=1e-3, resume=True))


def test_same_seed_same_weights_other_seed_differs(tiny_data: Path, tmp_path: Path) -> None:
    train(cfg(tiny_data, tmp_path / "a", agent="late_fusion", epochs=2))
    # DataLoader workers load the same batches in the same order: identical weights.
    train(cfg(tiny_data, tmp_path / "b", agent="late_fusion", epochs=2, num_workers=2))
    assert_same_weights(tmp_path / "a" / "last", tmp_path / "b" / "last")
    train(cfg(tiny_data, tmp_path / "c", agent="late_fusion", epochs=2, seed=1))
    wa, wc = weights(tmp_path / "a" / "last"), weights(tmp_path / "c" / "last")
    assert not all(torch.equal(wa[k], wc[k]) for k in wa)
    rec = json.loads((tmp_path / "a" / "metrics.jsonl").read_text().splitlines()[-1])
    # LateFusion has no light/stop heads: accuracy undefined, penalties still reported.
    assert rec["val_light_accuracy"] is None and rec["val_penalty_speed"] is not None


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        ({"no_csg": True}, {"csg": False, "lambda_red": 0.5}),
        ({"no_penalty": True}, {"csg": True, "lambda_red": 0.0, "lambda_stop": 0.0}),
        (
            {"lambda_red": 0.3, "lambda_speed": 0.02, "lambda_stop": 0.7},
            {"lambda_red": 0.3, "lambda_speed": 0.02, "lambda_stop": 0.7},
        ),
    ],
)
def test_ablation_flags_reach_the_checkpoint(
    tiny_data: Path, tmp_path: Path, flags: dict, expected: dict
) -> None:
    best = train(cfg(tiny_data, tmp_path / "run", **flags))
    kind, mcfg, meta = read_checkpoint_config(best)
    assert kind == "pcsg"
    for key, value in expected.items():
        assert getattr(mcfg, key) == value, key
    assert meta["train"]["no_csg"] == flags.get("no_csg", False)
    if flags.get("no_csg"):
        rec = json.loads((tmp_path / "run" / "metrics.jsonl").read_text())
        assert "seg_front" not in rec["val_terms"]


class _Probe(torch.nn.Module):
    """Records the dtype its linear layer computes in; returns it as an output."""

    def __init__(self) -> None:
        super().__init__()
        self.linear = torch.nn.Linear(3, 2)
        self.seen: torch.dtype | None = None

    def forward(self, batch: dict) -> dict:
        y = self.linear(batch["x"])
        self.seen = y.dtype
        return {"y": y, "index": torch.arange(2)}


@pytest.mark.parametrize(
    ("precision", "inner"), [("fp32", torch.float32), ("bf16", torch.bfloat16)]
)
def test_precision_forward_autocasts_and_returns_float32(
    precision: str, inner: torch.dtype
) -> None:
    probe = _Probe()
    out = precision_forward(probe, {"x": torch.ones(4, 3)}, precision)
    assert probe.seen == inner  # the matrix product ran in the asked arithmetic
    assert out["y"].dtype == torch.float32  # the loss always sums float32
    assert out["index"].dtype == torch.int64  # integer outputs are left alone
    assert torch.allclose(out["y"], probe.linear(torch.ones(4, 3)), atol=0.05)


def test_bf16_run_trains_and_records_its_precision(tiny_data: Path, tmp_path: Path) -> None:
    run = tmp_path / "bf16"
    train(cfg(tiny_data, run, precision="bf16", epochs=2))
    recs = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert all(np.isfinite(r["train_loss"]) and np.isfinite(r["val_loss"]) for r in recs)
    assert json.loads((run / "train_config.json").read_text())["train"]["precision"] == "bf16"
    w = weights(run / "last")
    assert all(v.dtype in (torch.float32, torch.int64) for v in w.values())  # a float32 checkpoint
    fp32 = tmp_path / "fp32"
    train(cfg(tiny_data, fp32, epochs=2))
    assert not all(torch.equal(w[k], weights(fp32 / "last")[k]) for k in w)
    with pytest.raises(ValueError, match="precision"):  # the arithmetic is part of the run
        train(cfg(tiny_data, run, precision="fp32", epochs=3, resume=True))
    with pytest.raises(ValueError, match=r"TrainConfig\.precision must be one of"):
        cfg(tiny_data, run, precision="fp16")


def test_episode_pool_sampler_is_a_seeded_permutation() -> None:
    eps = [range(0, 5), range(5, 8), range(8, 20), range(20, 21)]
    s = EpisodePoolSampler(eps, pool_episodes=2, seed=3)
    s.set_epoch(1)
    order = list(s)
    assert sorted(order) == list(range(21)) and len(s) == 21
    assert order == list(s)  # a function of (seed, epoch)
    s.set_epoch(2)
    assert list(s) != order
    # A pool's frames come together: some prefix of the order is exactly two whole episodes.
    pairs = [set(eps[a]) | set(eps[b]) for a in range(4) for b in range(a + 1, 4)]
    assert any(set(order[: len(p)]) == p for p in pairs)
    # Pools of one episode keep every episode contiguous (4 runs); one pool mixes them all.
    ep_of = {i: k for k, r in enumerate(eps) for i in r}
    s1 = EpisodePoolSampler(eps, pool_episodes=1, seed=3)
    runs = [ep_of[i] for i in s1]
    assert sum(a != b for a, b in itertools.pairwise(runs)) == 3
    s4 = EpisodePoolSampler(eps, pool_episodes=4, seed=3)
    runs = [ep_of[i] for i in s4]
    assert sum(a != b for a, b in itertools.pairwise(runs)) > 3


def test_default_val_towns() -> None:
    assert default_val_towns(["town07-like", "town01-like", "town10-like"]) == ("town10-like",)
    with pytest.raises(ValueError, match="at least two"):
        default_val_towns(["town01-like"])


def test_clear_errors(tiny_data: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nowhere"):
        train(cfg(tmp_path / "nowhere", tmp_path / "r0"))
    bad = tmp_path / "bad"
    shutil.copytree(tiny_data, bad)
    (bad / "info.json").write_text("{not json")
    with pytest.raises(DatasetError, match=r"info\.json"):
        train(cfg(bad, tmp_path / "r1"))
    with pytest.raises(ValueError, match=r"sensor preset 'small'.*'paper'"):
        train(cfg(tiny_data, tmp_path / "r2", preset="paper"))
    with pytest.raises(ValueError, match="unknown validation town"):
        train(cfg(tiny_data, tmp_path / "r3", val_towns=("town05-like",)))
    single = write_tiny_dataset(tmp_path / "single", towns=("town01-like",), frames=4)
    with pytest.raises(ValueError, match="at least two"):
        train(cfg(single, tmp_path / "r5"))
    # An explicit empty split trains without validation; best then follows the training loss.
    best = train(cfg(single, tmp_path / "r6", val_towns=()))
    rec = json.loads((tmp_path / "r6" / "metrics.jsonl").read_text())
    assert rec["val_samples"] == 0 and rec["val_loss"] is None
    assert rec["best_value"] == rec["train_loss"] and best.is_dir()


def test_a_warm_start_begins_from_the_init_checkpoints_weights(
    tiny_data: Path, tmp_path: Path
) -> None:
    a = train(cfg(tiny_data, tmp_path / "a", agent="late_fusion", seed=0)).parent
    # Another seed, a vanishing learning rate: the weights stay those of the init checkpoint.
    b = train(
        cfg(tiny_data, tmp_path / "b", agent="late_fusion", seed=1, lr=1e-12, init=str(a / "last"))
    )
    fresh = train(cfg(tiny_data, tmp_path / "c", agent="late_fusion", seed=1, lr=1e-12)).parent
    wa, wb, wc = weights(a / "last"), weights(b.parent / "last"), weights(fresh / "last")
    params = [k for k in wa if "running" not in k and "num_batches" not in k]
    assert all(torch.allclose(wa[k], wb[k], atol=1e-6) for k in params)
    assert not all(torch.allclose(wa[k], wc[k], atol=1e-6) for k in params)
    with pytest.raises(ValueError, match="warm start"):
        train(cfg(tiny_data, tmp_path / "d", agent="pcsg", init=str(a / "last")))
    with pytest.raises(ValueError, match="no checkpoint"):
        cfg(tiny_data, tmp_path / "e", init=str(tmp_path / "nothing"))


class _ScriptedEvaluator:
    """Driving scores by epoch, as a closed-loop evaluator would return them."""

    def __init__(self, scores: dict[int, float]) -> None:
        self.scores, self.calls = scores, []

    def __call__(self, checkpoint: Path, out: Path):
        from pcsg_bench.agents.closed_loop_eval import ClosedLoopScores

        _, _, meta = load_checkpoint(checkpoint)  # a loadable checkpoint of the epoch
        assert not out.exists()
        out.mkdir(parents=True)
        (out / "results.json").write_text("{}")
        self.calls.append(meta["epoch"])
        ds = self.scores[meta["epoch"]]
        return ClosedLoopScores(
            driving_score=ds, route_completion=2 * ds, infraction_penalty=0.5, runs=3
        )


def test_closed_loop_evaluations_select_best_by_driving_score(tiny_data: Path, tmp_path: Path):
    run = tmp_path / "run"
    evaluator = _ScriptedEvaluator({2: 40.0, 3: 20.0})
    config = cfg(tiny_data, run, epochs=3, eval_every=2, best_metric="driving_score")
    train(config, evaluator)
    assert evaluator.calls == [2, 3]  # every 2nd epoch, and the last
    recs = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["eval_driving_score"] for r in recs] == [None, 40.0, 20.0]
    assert recs[1]["eval_route_completion"] == 80.0 and recs[1]["eval_runs"] == 3
    assert [r["is_best"] for r in recs] == [False, True, False]
    assert recs[2]["best_value"] == 40.0  # reported as the driving score, higher is better
    assert load_checkpoint(run / "best")[2]["epoch"] == 2
    assert sorted(p.name for p in (run / "eval").iterdir()) == ["epoch-0002", "epoch-0003"]
    # Resumed for one more epoch: the best so far (epoch 2's 40 %) still has to be beaten.
    more = _ScriptedEvaluator({4: 30.0})
    train(
        cfg(tiny_data, run, epochs=4, eval_every=2, best_metric="driving_score", resume=True), more
    )
    last = json.loads((run / "metrics.jsonl").read_text().splitlines()[-1])
    assert more.calls == [4] and not last["is_best"] and last["best_value"] == 40.0


def test_closed_loop_evaluation_needs_an_evaluator_and_a_suite(tiny_data: Path, tmp_path: Path):
    with pytest.raises(ValueError, match="needs an evaluator"):
        train(cfg(tiny_data, tmp_path / "run", eval_every=1))
    with pytest.raises(ValueError, match="needs closed-loop evaluations"):
        cfg(tiny_data, tmp_path / "run", best_metric="driving_score")
    with pytest.raises(ValueError, match="has 2 routes"):
        cfg(tiny_data, tmp_path / "run", eval_every=1, eval_suite="smoke", eval_routes=3)
    with pytest.raises(ValueError, match="no-such-suite"):
        cfg(tiny_data, tmp_path / "run", eval_every=1, eval_suite="no-such-suite")


def test_resume_of_a_missing_folder_starts_a_new_run_with_a_note(tiny_data, tmp_path, caplog):
    fresh, resumed = tmp_path / "fresh", tmp_path / "resumed"
    train(cfg(tiny_data, fresh))
    with caplog.at_level("WARNING"):
        train(cfg(tiny_data, resumed, resume=True))
    assert "nothing to resume" in caplog.text
    assert_same_weights(fresh / "best", resumed / "best")


@pytest.mark.parametrize("damage", ["truncated episode", "garbage stats"])
def test_a_damaged_dataset_is_refused_before_the_run_writes_anything(
    tiny_data: Path, tmp_path: Path, damage: str
) -> None:
    data = tmp_path / "data"
    shutil.copytree(tiny_data, data)
    if damage == "truncated episode":
        episode = sorted((data / "episodes").glob("*.npz"))[1]
        episode.write_bytes(episode.read_bytes()[:1000])
        match = "corrupt episode file"
    else:
        stats = json.loads((data / "stats.json").read_text())
        stats["frames"] = -5
        (data / "stats.json").write_text(json.dumps(stats))
        match = "do not match"
    run = tmp_path / "run"
    with pytest.raises(DatasetError, match=match):
        train(cfg(data, run))
    assert not run.exists()  # nothing that would block or confuse the rerun
