"""On-policy relabelling: a learner drives, the expert labels its states (``collect --policy``)."""

from __future__ import annotations

import numpy as np
import pytest

from pcsg_bench.agents.pretrained import pretrained_checkpoint
from pcsg_bench.expert.recorder import CollectConfig, plan_episodes, record_episode

POLICY = str(pretrained_checkpoint("pcsg-small"))


def _config(**kwargs) -> CollectConfig:
    return CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small", **kwargs)


@pytest.fixture(scope="module")
def plain() -> dict[str, np.ndarray]:
    """The expert's own recording of the episode."""
    return record_episode(_config(), plan_episodes(_config(), 1)[0])[0]


def test_with_beta_one_the_expert_drives_and_labels_exactly_as_a_recording(plain):
    cfg = _config(policy=POLICY, beta=1.0)
    mixed, meta = record_episode(cfg, plan_episodes(cfg, 1)[0])
    assert meta["policy"]["expert_steps"] == meta["steps"]  # β = 1: every control the expert's
    n = len(plain["pose"])  # the plain recording leaves out the last 4 frames (no full future)
    assert len(mixed["pose"]) == n + 4
    for name in ("pose", "control", "rgb", "target_point", "traffic_light"):
        np.testing.assert_array_equal(mixed[name][:n], plain[name], err_msg=name)
    # Labels computed by forking each state equal the recorded future of the same episode.
    np.testing.assert_allclose(mixed["waypoints"][:n], plain["waypoints"], atol=1e-5)


def _learner_episode(beta: float, plain: dict, critical: bool) -> float:
    cfg = _config(policy=POLICY, beta=beta)
    frames, meta = record_episode(cfg, plan_episodes(cfg, 1)[0])
    policy = meta["policy"]
    assert policy["checkpoint"] == POLICY and policy["beta"] == beta
    assert policy["recorded_frames"] == len(frames["pose"])
    k = min(len(plain["pose"]), len(frames["pose"]))
    assert not np.array_equal(frames["pose"][:k], plain["pose"][:k])  # other states
    assert np.isfinite(frames["waypoints"]).all() and frames["waypoints"].shape[1:] == (4, 2)
    if critical:  # the critical states alone: those where learner and expert disagree
        crit = _config(policy=POLICY, beta=beta, critical_only=True)
        kept, meta_c = record_episode(crit, plan_episodes(crit, 1)[0])
        assert len(kept["pose"]) == policy["critical_frames"] == meta_c["policy"]["critical_frames"]
        assert 0 < len(kept["pose"]) < len(frames["pose"])
    return policy["expert_steps"] / meta["steps"]


@pytest.mark.slow  # ~15 s; the default run has the exact β = 1 labels and `pcsg-bench dagger`
def test_a_beta_mixture_of_learner_and_expert_drives_and_the_expert_labels_its_states(plain):
    # Mostly the expert, so that the route ends soon; the learner's steps move the states.
    assert 0.7 < _learner_episode(0.8, plain, critical=False) < 0.9


@pytest.mark.slow
def test_the_learner_alone_drives_and_the_expert_keeps_its_critical_states(plain):
    # The shipped model stands for long on this route: about 3 min of wall time.
    assert _learner_episode(0.0, plain, critical=True) == 0.0


def test_bad_on_policy_configs_fail_in_one_line():
    with pytest.raises(ValueError, match="need a policy"):
        _config(beta=0.5)
    with pytest.raises(ValueError, match="not found"):
        _config(policy="no/such/checkpoint")
    with pytest.raises(ValueError, match="beta"):
        _config(policy=POLICY, beta=1.5)
