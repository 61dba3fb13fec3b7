"""The recorder: exact round trips, waypoint/label semantics, resume after kill -9, DART noise."""

import numpy as np
import pytest

from pcsg_bench.dataset import read_episode
from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.expert.recorder import CollectConfig, collect, plan_episodes, record_episode


def test_round_trip_and_waypoints(tmp_path):
    cfg = CollectConfig(out=str(tmp_path / "ds"), suite="smoke", episodes=1, sensors="small")
    info = collect(cfg, progress=False)
    (episode,) = info["episodes"]
    stored = read_episode(tmp_path / "ds" / episode["file"])
    again, _meta = record_episode(cfg, plan_episodes(cfg, 1)[0])
    assert stored.keys() == again.keys()
    for name in stored:
        np.testing.assert_array_equal(
            stored[name], again[name], err_msg=name
        )  # deterministic, bit-exact
    # Waypoints of frame t: poses of frames t+1..t+4 in frame t's ego frame.
    pose, wp = stored["pose"].astype(np.float64), stored["waypoints"]
    for t in range(len(pose) - 4):
        expected = world_to_ego(pose[t + 1 : t + 5, :2], pose[t, :2], float(pose[t, 2]))
        np.testing.assert_allclose(wp[t], expected, atol=1e-4)
    assert stored["rgb"].dtype == np.uint8 and stored["lidar_bev"].shape[1:] == (2, 128, 128)
    assert np.all(np.isin(stored["seg_front"], [0, 1, 2, 3]))


def test_red_light_frames_label_the_light_and_line():
    # The expert waits at the signal of smoke/signal-left on some seeds; find such frames.
    for seed in range(12):
        cfg = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small", seed=seed)
        frames, _meta = record_episode(cfg, plan_episodes(cfg, 1)[0])
        waiting = (frames["measurements"][:, 0] < 0.05) & (frames["hazards"][:, 2] == 1)
        if waiting.any():
            break
    else:
        pytest.fail("the expert never waited at a red light in 12 seeds")
    assert np.all(frames["traffic_light"][waiting] == 0)
    lines = frames["stop_line"][waiting]
    assert np.all(np.isfinite(lines))
    assert np.all(lines[:, :, 0] > 0.0)  # ahead of the ego
    assert np.all(lines[:, :, 0] < 10.0)


def test_noise_changes_driving_but_not_the_labels():
    base = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small")
    noisy = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small", noise=0.3)
    plan = plan_episodes(base, 1)[0]
    a, _ = record_episode(base, plan)
    b, _ = record_episode(noisy, plan)
    assert not np.array_equal(a["pose"], b["pose"])  # the executed controls differ
    # Labels are the clean expert's: its throttle/brake stay in the expert's ranges.
    assert np.all(b["control"][:, 1] <= 0.75 + 1e-6)


def test_drop_infractions_and_flagging(tmp_path):
    cfg = CollectConfig(
        out=str(tmp_path / "kept"),
        suite="smoke",
        episodes=2,
        sensors="small",
        rule_violation_rate=1.0,
    )
    info = collect(cfg, progress=False)
    assert info["totals"]["flagged_episodes"] >= 1
    drop = CollectConfig(
        out=str(tmp_path / "dropped"),
        suite="smoke",
        episodes=2,
        sensors="small",
        rule_violation_rate=1.0,
        drop_infractions=True,
    )
    info2 = collect(drop, progress=False)
    assert info2["totals"]["episodes"] < info["totals"]["episodes"]


def test_existing_output_needs_resume(tmp_path):
    cfg = CollectConfig(out=str(tmp_path / "ds"), suite="smoke", episodes=1, sensors="small")
    collect(cfg, progress=False)
    with pytest.raises(FileExistsError, match="--resume"):
        collect(cfg, progress=False)


def test_bad_config():
    with pytest.raises(ValueError, match="exactly one"):
        CollectConfig(out="x")
    with pytest.raises(ValueError, match="its towns"):
        CollectConfig(out="x", episodes=1, towns=("town05-like",))


def test_a_frame_holds_the_executed_action_and_the_rewards_paid_until_the_next_frame():
    import gymnasium as gym

    from pcsg_bench.expert.autopilot import Expert
    from pcsg_bench.expert.recorder import RECORD_EVERY
    from pcsg_bench.rollout import run_episode

    cfg = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small")
    plan = plan_episodes(cfg, 1)[0]
    frames, _meta = record_episode(cfg, plan)
    # The same episode driven again, the reward of every step kept.
    paid, actions = [], []
    env = gym.make("PCSGUrban-v0", suite="smoke", route=plan.route_id)
    run_episode(
        env,
        Expert(seed=plan.seed),
        plan.seed,
        on_step=lambda _env, _obs, info: paid.append(sum(info["rewards"].values())),
        on_action=lambda _env, _obs, action: actions.append(action) or action,
    )
    paid = paid[1:]  # the reset's info pays nothing
    n = len(frames["reward"])
    expected = [sum(paid[i * RECORD_EVERY : (i + 1) * RECORD_EVERY]) for i in range(n)]
    np.testing.assert_array_equal(frames["reward"], np.float32(expected))
    np.testing.assert_array_equal(frames["action"], np.array(actions[::RECORD_EVERY][:n]))
    np.testing.assert_array_equal(frames["action"], frames["control"])  # no noise: the same
    assert frames["reward"].sum() > 0


def test_recovery_views_render_a_shifted_pose_whose_labels_lead_back():
    base = CollectConfig(out="unused", suite="smoke", episodes=1, sensors="small")
    plan = plan_episodes(base, 1)[0]
    a, meta_a = record_episode(base, plan)
    # Every frame shifted sideways, none rotated: its labels are the true ones moved by the shift.
    shifted = CollectConfig(
        out="unused", suite="smoke", episodes=1, sensors="small", recovery_rate=1.0, recovery_yaw=0
    )
    b, meta_b = record_episode(shifted, plan)
    assert "recovery_frames" not in meta_a and meta_b["recovery_frames"] == len(b["pose"])
    # The views are observations only: the expert drove exactly the same episode.
    for name in ("pose", "control", "measurements", "action", "reward", "traffic_light"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    moved = b["waypoints"] - a["waypoints"]  # (N, 4, 2): (0, −shift) for all four waypoints
    shift = -moved[:, :1, 1]
    np.testing.assert_allclose(moved[..., 0], 0.0, atol=1e-3)
    np.testing.assert_allclose(moved[..., 1], -np.repeat(shift, 4, axis=1), atol=1e-3)
    np.testing.assert_allclose(b["target_point"] - a["target_point"], moved[:, 0], atol=1e-3)
    assert np.all(np.abs(shift) <= 1.0 + 1e-4) and np.std(shift) > 0.3  # uniform in ±1 m
    assert not np.array_equal(a["rgb"], b["rgb"]) and not np.array_equal(
        a["seg_topdown"], b["seg_topdown"]
    )
    # Half the frames at the default rate, rotated too; the rest are the plain frames.
    half = CollectConfig(
        out="unused", suite="smoke", episodes=1, sensors="small", recovery_rate=0.5
    )
    c, meta_c = record_episode(half, plan)
    plain = np.all(c["target_point"] == a["target_point"], axis=1)
    assert meta_c["recovery_frames"] == int((~plain).sum())
    assert 0.3 < meta_c["recovery_frames"] / len(plain) < 0.7
    np.testing.assert_array_equal(c["rgb"][plain], a["rgb"][plain])
    with pytest.raises(ValueError, match="recovery_shift"):
        CollectConfig(out="x", suite="smoke", episodes=1, recovery_shift=3.0)
