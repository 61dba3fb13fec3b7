"""train_rl: a run folder with every artefact, exact resume rules, the RL view in the zip."""

from __future__ import annotations

import json

import pytest

from pcsg_bench.rl.agent import read_rl_metadata
from pcsg_bench.rl.callbacks import latest_checkpoint
from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.train_config import RLTrainConfig
from pcsg_bench.rl.training import train_rl


def _config(out, **kw) -> RLTrainConfig:
    base = {
        "out": str(out),
        "sensors": None,
        "steps": 256,
        "envs": 2,
        "n_steps": 64,
        "batch_size": 64,
        "eval_every": 0,
        "checkpoint_every": 128,
        "progress": False,
        "stall_timeout": 5.0,
    }
    return RLTrainConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rl") / "ppo"
    # One evaluation on one smoke route: the stall rule does not apply there, so give it a
    # policy that moves (PPO's initial mean action is ~0: it creeps); keep it cheap with no sensors.
    train_rl(_config(out, eval_every=256, eval_episodes=1))
    return out


def test_a_run_writes_models_checkpoints_logs_and_evaluations(ppo_run):
    for name in ("config.json", "model.zip", "rl_env.json", "metrics.jsonl"):
        assert (ppo_run / name).is_file(), name
    assert list((ppo_run / "tb").glob("events.out.tfevents.*"))
    assert latest_checkpoint(ppo_run)[0] == 256
    assert (ppo_run / "checkpoints" / "step_000000128.zip").is_file()
    evaluation = json.loads((ppo_run / "evaluations.jsonl").read_text().splitlines()[0])
    assert evaluation["step"] == 256
    assert 0.0 <= evaluation["driving_score"] <= evaluation["route_completion"] <= 100.0
    assert (ppo_run / "best" / "model.zip").is_file()
    steps = [json.loads(line)["time/total_timesteps"] for line in open(ppo_run / "metrics.jsonl")]
    assert steps[-1] == 256


def test_a_run_shorter_than_eval_every_is_evaluated_at_its_end_and_has_a_best_model(tmp_path):
    out = tmp_path / "short"
    train_rl(_config(out, steps=128, eval_every=10_000, eval_episodes=1))
    evaluations = (out / "evaluations.jsonl").read_text().splitlines()
    assert [json.loads(e)["step"] for e in evaluations] == [128]
    assert (out / "best" / "model.zip").is_file()


def test_the_zip_itself_records_the_rl_view(ppo_run):
    (ppo_run / "rl_env.json").rename(ppo_run / "rl_env.json.bak")
    try:
        env, algo = read_rl_metadata(ppo_run / "model.zip")
    finally:
        (ppo_run / "rl_env.json.bak").rename(ppo_run / "rl_env.json")
    assert env == RLEnvConfig(sensors=None, stall_timeout=5.0) and algo == "ppo"


def test_an_existing_run_needs_resume_and_resume_needs_the_same_config(ppo_run):
    with pytest.raises(FileExistsError, match="--resume"):
        train_rl(_config(ppo_run))
    with pytest.raises(ValueError, match="learning_rate"):
        train_rl(_config(ppo_run, resume=True, learning_rate=1e-3))


def test_resume_continues_from_the_newest_checkpoint(tmp_path):
    out = tmp_path / "run"
    train_rl(_config(out, steps=128))
    train_rl(_config(out, steps=256, resume=True))
    assert latest_checkpoint(out)[0] == 256
    steps = [json.loads(line)["time/total_timesteps"] for line in open(out / "metrics.jsonl")]
    assert steps == [128, 256]


def test_resume_of_a_missing_folder_or_a_run_without_checkpoint_starts_fresh(tmp_path, caplog):
    out = tmp_path / "none"
    with caplog.at_level("WARNING"):
        train_rl(_config(out, steps=128, resume=True))
    assert "nothing to resume" in caplog.text and latest_checkpoint(out)[0] == 128
    # A run killed before its first checkpoint: its config is there, no checkpoint.
    for checkpoint in (out / "checkpoints").iterdir():
        checkpoint.unlink()
    caplog.clear()
    with caplog.at_level("WARNING"):
        train_rl(_config(out, steps=128, resume=True))
    assert "no checkpoint was saved yet" in caplog.text
    steps = [json.loads(line)["time/total_timesteps"] for line in open(out / "metrics.jsonl")]
    assert steps == [128]  # the attempt's log was replaced, not appended to


def test_sac_trains_and_saves_its_replay_buffer(tmp_path):
    out = tmp_path / "sac"
    train_rl(_config(out, algo="sac", steps=128, envs=1, learning_starts=64, buffer_size=500))
    assert (out / "checkpoints" / "replay_buffer.pkl").is_file()
    assert read_rl_metadata(out)[1] == "sac"


@pytest.mark.parametrize(
    ("field", "value"), [("algo", "dqn"), ("vec", "ray"), ("steps", 0), ("gamma", 1.5)]
)
def test_bad_values_are_refused(tmp_path, field, value):
    with pytest.raises(ValueError, match=field):
        _config(tmp_path, **{field: value})
