"""Tests of the dataset format: schema, atomic writer, resume, concurrency, reader, index, Dataset."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import pickle
import signal
import struct
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from pcsg_bench.dataset import (
    DatasetError,
    DatasetWriter,
    DrivingDataset,
    dataset_features,
    dataset_info,
    load_dataset_info,
    load_dataset_stats,
    read_episode,
    read_episode_record,
    rebuild_info,
    split_by_town,
    stack_frames,
    validate_frames,
)
from pcsg_bench.dataset.storage import WRITERS_DIR, temp_path
from pcsg_bench.dataset.torch_dataset import FrameBatches

FEATURES = dataset_features("small")
ENV = "PCSGUrban-v0"
FORK = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
needs_fork = pytest.mark.skipif(FORK is None, reason="needs the fork start method")


def make_frames(n: int, seed: int) -> dict[str, np.ndarray]:
    """A synthetic, schema-valid episode of ``n`` frames (low entropy so it compresses fast)."""
    rng = np.random.default_rng(seed)
    f: dict[str, np.ndarray] = {}
    for name, spec in FEATURES.items():
        shape = (n, *spec.shape)
        if spec.classes is not None:
            f[name] = rng.integers(0, len(spec.classes), shape).astype(spec.dtype)
        elif name == "rgb":
            f[name] = np.broadcast_to(rng.integers(0, 256, (n, 1, spec.shape[1], 3)), shape).astype(
                np.uint8
            )
        elif name == "hazards":
            f[name] = rng.integers(0, 2, shape).astype(np.uint8)
        elif name == "lidar_bev":
            f[name] = (rng.integers(0, 6, shape) / 5).astype(np.float32)
        elif name == "control":
            f[name] = rng.uniform(0, 1, shape).astype(np.float32)
        else:
            f[name] = rng.normal(size=shape).astype(np.float32)
    f["stop_line"][::2] = np.nan  # no stop line in even frames
    return f


def make_meta(town: str = "town01", route: str = "r0", seed: int = 0, **infractions: int) -> dict:
    return {
        "town": town,
        "route": route,
        "seed": seed,
        "infractions": dict(infractions),
        "status": "Completed",
        "route_completion": 100.0,
    }


def open_writer(root: Path, **kw) -> DatasetWriter:
    args = dict(
        env_id=ENV, sensor_preset="small", expert_version="test-1", config={"towns": ["town01"]}
    )
    args.update(kw)
    return DatasetWriter(root, **args)


# Three small episodes used by the resume/concurrency tests: id -> (frames, meta).
EPISODES = {
    "a": (make_frames(3, 1), make_meta("town01", "r0", 1)),
    "b": (make_frames(2, 2), make_meta("town02", "r1", 2, collisions_vehicle=1)),
    "c": (make_frames(4, 3), make_meta("town01", "r2", 3)),
}


def write_all(root: Path, ids: list[str]) -> DatasetWriter:
    w = open_writer(root)
    for eid in ids:
        w.write_episode(eid, *EPISODES[eid])
    return w


def index_bytes(root: Path) -> tuple[bytes, bytes]:
    return (root / "info.json").read_bytes(), (root / "stats.json").read_bytes()


def episode_bytes(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((root / "episodes").iterdir())}


# -- schema ---------------------------------------------------------------------------------


def test_schema_follows_presets_and_labels_contract() -> None:
    small, paper = dataset_features("small"), dataset_features("paper")
    expected = {
        "rgb": ("uint8", (96, 128, 3)),
        "lidar_bev": ("float32", (2, 128, 128)),
        "measurements": ("float32", (4,)),
        "target_point": ("float32", (2,)),
        "command": ("int8", ()),
        "waypoints": ("float32", (4, 2)),
        "seg_front": ("uint8", (96, 128)),
        "seg_topdown": ("uint8", (128, 128)),
        "traffic_light": ("int8", ()),
        "stop_sign": ("int8", ()),
        "stop_line": ("float32", (2, 2)),
        "control": ("float32", (3,)),
        "hazards": ("uint8", (4,)),
        "pose": ("float32", (3,)),
    }
    assert {k: (s.dtype, s.shape) for k, s in small.items()} == expected
    assert paper["rgb"].shape == (300, 400, 3) and paper["seg_front"].shape == (300, 400)
    assert paper["lidar_bev"].shape == (2, 256, 256) and paper["seg_topdown"].shape == (256, 256)
    with pytest.raises(ValueError, match="unknown sensor preset"):
        dataset_features("huge")


@pytest.mark.parametrize(
    ("feature", "mutate", "message"),
    [
        ("waypoints", lambda f: f["waypoints"].astype(np.float64), "dtype"),
        ("rgb", lambda f: f["rgb"][:, :, :-1], "shape"),
        ("command", lambda f: f["command"][:-1], "frames"),
        (
            "measurements",
            lambda f: np.where(f["measurements"] > 0, np.nan, 0).astype("f4"),
            "non-finite",
        ),
        ("stop_line", lambda f: np.full_like(f["stop_line"], np.inf), "NaN/inf"),
        ("seg_front", lambda f: np.full_like(f["seg_front"], 4), "classes"),
        ("traffic_light", lambda f: np.full_like(f["traffic_light"], -1), "classes"),
        ("control", lambda f: np.full_like(f["control"], 1.5), "above"),
        ("lidar_bev", lambda f: f["lidar_bev"] - 1, "below"),
        ("hazards", lambda f: f["hazards"] + 2, "above"),
        ("pose", lambda f: f["pose"].tolist(), "numpy array"),
    ],
)
def test_validation_error_names_feature(feature, mutate, message) -> None:
    frames = make_frames(3, 0)
    frames[feature] = mutate(frames)
    with pytest.raises(ValueError, match=message) as err:
        validate_frames(frames, FEATURES)
    assert repr(feature) in str(err.value)


def test_validation_partial_nan_stop_line_and_key_sets() -> None:
    frames = make_frames(3, 0)
    assert validate_frames(frames, FEATURES) == 3  # whole-frame NaN stop lines are fine
    frames["stop_line"][1, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"'stop_line'.*frame 1"):
        validate_frames(frames, FEATURES)
    frames = make_frames(3, 0)
    del frames["hazards"]
    with pytest.raises(ValueError, match="hazards"):
        validate_frames(frames, FEATURES)
    frames = make_frames(3, 0)
    frames["depth"] = np.zeros((3, 2), np.float32)
    with pytest.raises(ValueError, match="depth"):
        validate_frames(frames, FEATURES)


def test_stack_frames_builds_schema_exact_arrays() -> None:
    ref = make_frames(3, 5)
    steps = []
    for i in range(3):
        step = {k: v[i].astype(np.float64) if v.dtype.kind == "f" else v[i] for k, v in ref.items()}
        step["command"] = int(ref["command"][i])  # plain Python values, as an env produces
        step["hazards"] = [bool(x) for x in ref["hazards"][i]]
        step["extra_debug"] = "ignored"
        steps.append(step)
    out = stack_frames(steps, FEATURES)
    assert validate_frames(out, FEATURES) == 3
    for k in ref:
        assert out[k].dtype == ref[k].dtype
        np.testing.assert_array_equal(out[k], ref[k])
    steps[1]["command"] = 300
    with pytest.raises(ValueError, match="'command'"):
        stack_frames(steps, FEATURES)


# -- writer and reader ----------------------------------------------------------------------


def test_round_trip_is_bit_identical(tmp_path: Path) -> None:
    frames, meta = EPISODES["a"]
    w = open_writer(tmp_path / "ds")
    path = w.write_episode("a", frames, meta)
    assert path == tmp_path / "ds" / "episodes" / "a.npz"
    back = read_episode(path)
    assert list(back) == list(FEATURES)
    for k, v in frames.items():
        assert back[k].dtype == v.dtype and back[k].shape == v.shape
        assert np.array_equal(back[k], v, equal_nan=True), k
    assert back["stop_line"].tobytes() == frames["stop_line"].tobytes()  # NaN payloads too
    with np.load(path, allow_pickle=False) as npz:  # an ordinary npz for other tools
        assert np.array_equal(npz["rgb"], frames["rgb"])
    record = read_episode_record(path)
    assert record["meta"] == {**meta, "n_frames": 3}
    assert read_episode(path, ["command"]).keys() == {"command"}
    with pytest.raises(DatasetError, match="lacks feature"):
        read_episode(path, ["depth"])


def test_episode_files_are_byte_deterministic(tmp_path: Path) -> None:
    for d in ("x", "y"):
        write_all(tmp_path / d, ["a"])
    assert episode_bytes(tmp_path / "x") == episode_bytes(tmp_path / "y")
    with zipfile.ZipFile(tmp_path / "x" / "episodes" / "a.npz") as zf:  # no wall-clock stamps
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_meta_validation(tmp_path: Path) -> None:
    w = open_writer(tmp_path / "ds")
    frames = EPISODES["a"][0]
    bad = [
        ({"route": "r", "seed": 0, "infractions": {}}, "town"),
        ({**make_meta(), "seed": "zero"}, "seed"),
        ({**make_meta(), "infractions": {"red_light": -1}}, "infractions"),
        ({**make_meta(), "route_completion": float("nan")}, "NaN"),
        ({**make_meta(), "n_frames": 7}, "n_frames"),
        ({**make_meta(), "flagged": False}, "set by the dataset"),
    ]
    for meta, message in bad:
        with pytest.raises(ValueError, match=message):
            w.write_episode("a", frames, meta)
    with pytest.raises(ValueError, match="invalid episode id"):
        w.write_episode("../a", frames, make_meta())
    meta = {**make_meta(), "seed": np.int64(4), "score": np.float32(0.5)}  # NumPy scalars are fine
    w.write_episode("a", frames, meta)
    assert read_episode_record(w.root / "episodes" / "a.npz")["meta"]["seed"] == 4


def test_duplicate_episode_refused_unless_overwrite(tmp_path: Path) -> None:
    w = write_all(tmp_path / "ds", ["a"])
    with pytest.raises(FileExistsError, match="already recorded"):
        w.write_episode("a", *EPISODES["a"])
    w.write_episode("a", EPISODES["c"][0], EPISODES["a"][1], overwrite=True)
    assert read_episode(w.root / "episodes" / "a.npz")["rgb"].shape[0] == 4


def test_reopen_with_other_parameters_raises(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    open_writer(root).close()
    open_writer(root).close()  # same parameters: fine
    DatasetWriter.open(root).close()
    for kw, key in [
        ({"env_id": "PCSGUrban-v1"}, "env_id"),
        ({"sensor_preset": "paper"}, "sensor_preset"),
        ({"expert_version": "test-2"}, "expert_version"),
        ({"config": {"towns": ["town02"]}}, "config"),
        ({"fps": 10}, "fps"),
        ({"drop_infractions": True}, "drop_infractions"),
    ]:
        with pytest.raises(DatasetError, match=key):
            open_writer(root, **kw)
    foreign = tmp_path / "home"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("x")
    with pytest.raises(DatasetError, match="not a pcsg-bench dataset"):
        open_writer(foreign)
    with pytest.raises(ValueError, match="config"):
        open_writer(tmp_path / "bad", config={"x": object()})


def test_crash_leftovers_are_not_episodes_and_are_cleaned(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a"]).close()
    ep = root / "episodes"
    # A temporary of a writer that died (its token has no lock file).
    stray = temp_path(ep / "b.npz", "0" * 32)
    stray.write_bytes(b"half an episode")
    # A file truncated under its final name (e.g. copied off a full disk).
    full = (ep / "a.npz").read_bytes()
    (ep / "c.npz").write_bytes(full[: len(full) // 2])
    # An npz without its metadata member (not written by DatasetWriter).
    np.savez_compressed(ep / "d.npz", rgb=np.zeros((1, 2), np.uint8))
    w = open_writer(root)
    assert w.removed_temporaries == [stray] and not stray.exists()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert w.completed_episodes() == {"a"}
    assert {str(ep / "c.npz"), str(ep / "d.npz")} <= {
        str(m.message).split(": ")[0].replace("corrupt episode file ", "") for m in caught
    }
    with pytest.raises(DatasetError, match=r"c\.npz"):
        w.finalize()  # unreadable files are never silently left out of the index
    w.write_episode("c", *EPISODES["c"])  # re-recording replaces the truncated file
    (ep / "d.npz").unlink()
    info = w.finalize()
    assert [e["id"] for e in info["episodes"]] == ["a", "c"]


def test_live_writer_temporaries_survive_another_writer_opening(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    w1 = open_writer(root)
    token = w1._check_lock().token
    live = temp_path(root / "episodes" / "x.npz", token)
    live.write_bytes(b"being written")
    open_writer(root).close()
    assert live.exists()  # its owner holds its lock
    w1.close()
    w3 = open_writer(root)
    assert w3.removed_temporaries == [live] and not live.exists()
    w3.close()
    assert list((root / WRITERS_DIR).iterdir()) == []  # closed writers leave no lock files


def _write_then_hang(root: str, ids: list[str], ready: str) -> None:
    """Worker body: write ``ids`` and hang inside the rename of the last one (until killed)."""
    w = DatasetWriter.open(root)
    for eid in ids[:-1]:
        w.write_episode(eid, *EPISODES[eid])

    def hang(src: str, dst: str) -> None:
        Path(ready).write_text("temporary written")
        time.sleep(60)

    os.replace = hang  # this process only: it dies between writing the temp file and renaming
    w.write_episode(ids[-1], *EPISODES[ids[-1]])


@needs_fork
def test_kill9_then_resume_equals_uninterrupted_run(tmp_path: Path) -> None:
    ref = tmp_path / "ref"
    write_all(ref, ["c", "b", "a"]).finalize()  # another order: the index must not care
    root = tmp_path / "crashed"
    open_writer(root).close()
    ready = tmp_path / "ready"
    proc = FORK.Process(target=_write_then_hang, args=(str(root), ["a", "b", "c"], str(ready)))
    proc.start()
    deadline = time.monotonic() + 30
    while not ready.exists() and proc.is_alive() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert ready.exists(), "worker never reached the rename"
    os.kill(proc.pid, signal.SIGKILL)
    proc.join()
    assert proc.exitcode == -signal.SIGKILL
    leftovers = [p for p in (root / "episodes").iterdir() if p.name.endswith(".tmp")]
    assert len(leftovers) == 1 and leftovers[0].name.startswith(".c.npz.")
    w = open_writer(root)  # resume
    assert w.removed_temporaries == leftovers
    todo = sorted(set(EPISODES) - w.completed_episodes())
    assert todo == ["c"]
    for eid in todo:
        w.write_episode(eid, *EPISODES[eid])
    w.finalize()
    assert index_bytes(root) == index_bytes(ref)
    assert episode_bytes(root) == episode_bytes(ref)


def _write_some(root: str, ids: list[str]) -> None:
    w = DatasetWriter.open(root)
    for eid in ids:
        w.write_episode(eid, *EPISODES[eid])
    w.close()


@needs_fork
def test_two_processes_write_into_one_dataset(tmp_path: Path) -> None:
    ref = tmp_path / "ref"
    write_all(ref, ["a", "b", "c"]).finalize()
    root = tmp_path / "par"
    main = open_writer(root)
    procs = [FORK.Process(target=_write_some, args=(str(root), ids)) for ids in (["a", "c"], ["b"])]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
    assert [p.exitcode for p in procs] == [0, 0]
    assert main.completed_episodes() == {"a", "b", "c"}
    main.finalize()  # also removes the lock of the inherited child (it exited without close)
    # The child that inherited the writer took its own lock and never touched the parent's.
    assert [p.name for p in (root / WRITERS_DIR).iterdir()] == [f"{main._lock.token}.lock"]
    assert index_bytes(root) == index_bytes(ref)
    assert episode_bytes(root) == episode_bytes(ref)


def test_pickled_writer_gets_its_own_lock(tmp_path: Path) -> None:
    w = open_writer(tmp_path / "ds")
    clone = pickle.loads(pickle.dumps(w))
    assert clone._check_lock().token != w._check_lock().token
    clone.write_episode("a", *EPISODES["a"])
    assert w.completed_episodes() == {"a"}


def test_corrupt_episode_errors_name_the_file(tmp_path: Path) -> None:
    path = write_all(tmp_path / "ds", ["a"]).root / "episodes" / "a.npz"
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        member = zf.getinfo("rgb.npy")
    # Flip bytes inside the compressed rgb data: the zip structure stays valid, the data does not.
    off = member.header_offset
    name_len, extra_len = struct.unpack("<HH", data[off + 26 : off + 30])
    start = off + 30 + name_len + extra_len + member.compress_size // 2
    for i in range(start, start + 16):
        data[i] ^= 0xFF
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=r"corrupt episode file .*flipped\.npz"):
        read_episode(bad)
    short = tmp_path / "short.npz"
    short.write_bytes(path.read_bytes()[:-100])
    for reader in (read_episode, read_episode_record):
        with pytest.raises(DatasetError, match=r"corrupt episode file .*short\.npz"):
            reader(short)
    with pytest.raises(FileNotFoundError, match="missing"):
        read_episode(tmp_path / "missing.npz")


# -- index ----------------------------------------------------------------------------------


def test_info_and_stats_known_answers(tmp_path: Path) -> None:
    n1, n2 = 2, 3
    f1, f2 = make_frames(n1, 10), make_frames(n2, 11)
    f1["seg_front"][:] = 0
    f1["seg_front"][0, :2, :5] = 2  # 10 "object" pixels
    f2["seg_front"][:] = 3
    f1["traffic_light"][:] = [0, 3]
    f2["traffic_light"][:] = [2, 2, 3]
    f1["hazards"][:] = [[1, 0, 0, 0], [0, 0, 0, 0]]
    f2["hazards"][:] = [[1, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
    f1["stop_line"][:] = np.nan
    f2["stop_line"][:] = [[[np.nan] * 2] * 2, [[1, 2], [3, 4]], [[1, 2], [3, 4]]]
    root = tmp_path / "ds"
    w = open_writer(root)
    w.write_episode("e2", f2, make_meta("town02", 7, 5))
    w.write_episode("e1", f1, make_meta("town01", "r3", 4, red_light=2))
    info = w.finalize()

    assert info["env_id"] == ENV and info["fps"] == 2 and info["sensor_preset"]["name"] == "small"
    assert info["features"]["rgb"] == {"dtype": "uint8", "shape": [96, 128, 3]}
    assert info["features"]["stop_line"]["nan_allowed"] is True
    assert info["towns"] == ["town01", "town02"]
    assert info["routes"] == [7, "r3"] and info["seeds"] == [4, 5]
    assert info["config"] == {"towns": ["town01"]} and info["expert_version"] == "test-1"
    assert [e["id"] for e in info["episodes"]] == ["e1", "e2"]
    e1 = info["episodes"][0]
    assert e1["file"] == "episodes/e1.npz" and e1["n_frames"] == 2 and e1["flagged"] is True
    assert e1["status"] == "Completed" and e1["infractions"] == {"red_light": 2}
    t = info["totals"]
    assert (t["episodes"], t["frames"], t["duration_s"]) == (2, 5, 2.5)
    assert (t["flagged_episodes"], t["flagged_episode_ids"]) == (1, ["e1"])
    assert t["infractions"] == {"red_light": 2}
    assert t["per_town"] == {
        "town01": {"episodes": 1, "frames": 2, "flagged": 1},
        "town02": {"episodes": 1, "frames": 3, "flagged": 0},
    }
    assert load_dataset_info(root) == info

    stats = load_dataset_stats(root)
    px = 96 * 128
    seg = stats["histograms"]["seg_front"]
    assert seg["classes"] == ["road", "ground", "object", "other"]
    assert seg["counts"] == [2 * px - 10, 0, 10, 3 * px]
    assert stats["histograms"]["traffic_light"]["counts"] == [1, 0, 2, 2]
    assert stats["histograms"]["traffic_light"]["fractions"] == [0.2, 0.0, 0.4, 0.4]
    hz = stats["rates"]["hazards"]
    assert hz["components"] == ["vehicle", "pedestrian", "red_light", "stop_sign"]
    assert hz["counts"] == [2, 0, 1, 1] and hz["rates"] == [0.4, 0.0, 0.2, 0.2]
    assert hz["any"] == 3 and hz["any_rate"] == 0.6
    assert stats["presence"]["stop_line"] == {"present": 2, "rate": 0.4}
    for name in ("measurements", "target_point", "waypoints", "control"):
        allv = np.concatenate([f1[name], f2[name]]).astype(np.float64)
        m = stats["moments"][name]
        assert m["count"] == 5
        np.testing.assert_allclose(m["mean"], allv.mean(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(m["std"], allv.std(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(m["min"], allv.min(axis=0))
    rgb = np.concatenate([f1["rgb"], f2["rgb"]]).astype(np.float64)
    np.testing.assert_allclose(stats["moments"]["rgb"]["mean"], rgb.mean(axis=(0, 1, 2)))
    lidar = np.concatenate([f1["lidar_bev"], f2["lidar_bev"]]).astype(np.float64)
    np.testing.assert_allclose(stats["moments"]["lidar_bev"]["std"], lidar.std(axis=(0, 2, 3)))

    text = dataset_info(root)
    for needle in ("seg_topdown", "uint8", "(128, 128)", "frames            5", "town02", "e1"):
        assert needle in text, needle


def test_dropped_infraction_episodes(tmp_path: Path) -> None:
    w = open_writer(tmp_path / "ds", drop_infractions=True)
    w.write_episode("a", *EPISODES["a"])
    path = w.write_episode("b", *EPISODES["b"])  # has a vehicle collision
    assert path.name == "b.dropped.json" and not (w.root / "episodes" / "b.npz").exists()
    assert w.completed_episodes() == {"a", "b"}  # a resume does not drive it again
    info = w.finalize()
    assert [e["id"] for e in info["episodes"]] == ["a"]
    assert [(e["id"], e["reason"]) for e in info["dropped_episodes"]] == [("b", "infractions")]
    assert info["totals"]["dropped_episodes"] == 1 and info["totals"]["flagged_episodes"] == 0


def test_missing_or_corrupt_index(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_dataset_info(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="not a pcsg-bench dataset"):
        load_dataset_info(tmp_path / "empty")
    root = tmp_path / "ds"
    write_all(root, ["a", "b"]).finalize()
    good = index_bytes(root)
    (root / "info.json").write_text('{"format": "pcsg-bench-dataset", ')
    with pytest.raises(DatasetError, match=r"corrupt dataset index .*info\.json"):
        load_dataset_info(root)
    (root / "info.json").unlink()
    with pytest.raises(DatasetError, match="rebuild_info") as err:
        load_dataset_info(root)
    assert "not finalized" in str(err.value) and str(root) in str(err.value)
    rebuild_info(root)
    assert index_bytes(root) == good


def test_split_by_town(tmp_path: Path) -> None:
    info = write_all(tmp_path / "ds", ["a", "b", "c"]).finalize()
    assert split_by_town(info, ["town02"]) == (["a", "c"], ["b"])
    with pytest.raises(ValueError, match="unknown validation town"):
        split_by_town(info, ["town09"])
    with pytest.raises(ValueError, match="nothing to train on"):
        split_by_town(info, ["town01", "town02"])
    with pytest.raises(ValueError, match="at least one"):
        split_by_town(info, [])


# -- torch Dataset --------------------------------------------------------------------------


def test_driving_dataset_indexing_and_cache(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a", "b", "c"]).finalize()
    ds = DrivingDataset(root, cache_episodes=1)
    assert len(ds) == 3 + 2 + 4 and ds.episode_ids == ["a", "b", "c"]
    item = ds[4]  # frame 1 of episode b
    assert ds.frame_info(4).episode == "b" and ds.frame_info(4).frame == 1
    assert ds.frame_info(-1) == ds.frame_info(8)
    assert ds.frame_info(8).town == "town01" and ds.frame_info(8).route == "r2"
    frames_b = EPISODES["b"][0]
    assert item["rgb"].dtype == torch.uint8 and item["command"].dtype == torch.int8
    for k, v in frames_b.items():
        assert np.array_equal(item[k].numpy(), v[1], equal_nan=True), k
    item["rgb"].zero_()  # callers may modify items without corrupting the cache
    assert np.array_equal(ds[4]["rgb"].numpy(), frames_b["rgb"][1])
    ds[0]
    assert list(ds._cache) == ["a"]  # LRU of one episode
    with pytest.raises(IndexError):
        ds[9]
    sub = DrivingDataset(root, towns=["town01"], features=["rgb", "waypoints"])
    assert sub.episode_ids == ["a", "c"] and len(sub) == 7 and set(sub[0]) == {"rgb", "waypoints"}
    assert DrivingDataset(root, episodes=["c"]).episode_ids == ["c"]
    for kw, msg in [
        ({"towns": ["town9"]}, "unknown town"),
        ({"episodes": ["zz"]}, "unknown episode"),
        ({"features": ["depth"]}, "unknown feature"),
        ({"cache_episodes": -1}, "cache_episodes"),
    ]:
        with pytest.raises(ValueError, match=msg):
            DrivingDataset(root, **kw)
    state = pickle.loads(pickle.dumps(ds))  # spawn-safe, ships without its cache
    assert not state._cache and torch.equal(state[2]["rgb"], ds[2]["rgb"])


def test_driving_dataset_corrupt_file_is_named(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a"]).finalize()
    path = root / "episodes" / "a.npz"
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(DatasetError, match=r"a\.npz"):
        DrivingDataset(root)[0]


def test_dataloader_with_workers_matches_direct_indexing(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a", "b", "c"]).finalize()
    ds = DrivingDataset(root, features=["rgb", "waypoints", "stop_line", "command"])
    loader = torch.utils.data.DataLoader(ds, batch_size=2, num_workers=2, shuffle=False)
    batches = list(loader)
    assert sum(b["rgb"].shape[0] for b in batches) == len(ds)
    for name in ds.features:
        got = torch.cat([b[name] for b in batches])
        want = torch.stack([ds[i][name] for i in range(len(ds))])
        assert got.dtype == want.dtype
        assert np.array_equal(got.numpy(), want.numpy(), equal_nan=True), name


def test_batches_gather_what_collating_frames_gives(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a", "b", "c"]).finalize()
    ds = DrivingDataset(root, cache_episodes=1)
    picks = [[8, 0, 4, 1, 3], [2], [5, 6, 7, 5]]  # across episodes, out of order, repeated
    loader = torch.utils.data.DataLoader(
        FrameBatches(ds), sampler=picks, batch_size=None, num_workers=2
    )
    for indices, got in zip(picks, loader, strict=True):
        want = torch.utils.data.default_collate([ds[i] for i in indices])
        assert got.keys() == want.keys()
        for name in ds.features:
            assert got[name].dtype == want[name].dtype, name
            assert np.array_equal(got[name].numpy(), want[name].numpy(), equal_nan=True), name
    batch = ds.get_batch([4, 4])
    batch["rgb"].zero_()  # a batch is a copy: the cached episode is untouched
    assert np.array_equal(ds[4]["rgb"].numpy(), EPISODES["b"][0]["rgb"][1])


def test_index_files_are_strict_json(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write_all(root, ["a", "b"]).finalize()

    def reject(constant: str) -> None:
        raise AssertionError(f"non-standard JSON constant {constant}")

    for name in ("info.json", "stats.json", "collection.json"):
        json.loads((root / name).read_text(), parse_constant=reject)


def test_zero_frame_episode_is_recorded_and_indexed(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    w = write_all(root, ["a"])
    empty = {k: np.zeros((0, *s.shape), s.dtype) for k, s in FEATURES.items()}
    w.write_episode("z", empty, make_meta("town03", "r9", 9))  # e.g. failed at the first step
    info = w.finalize()
    assert info["totals"]["frames"] == 3 and info["totals"]["per_town"]["town03"]["frames"] == 0
    assert read_episode(root / "episodes" / "z.npz")["rgb"].shape == (0, 96, 128, 3)
    assert load_dataset_stats(root)["moments"]["control"]["count"] == 3
    assert len(DrivingDataset(root)) == 3 and DrivingDataset(root).frame_info(2).episode == "a"
