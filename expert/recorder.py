"""The dataset recorder behind ``pcsg-bench collect``: the expert drives, sensors and labels are
recorded at 2 Hz (every 5th 10 Hz step, as TransFuser records every 10th 20 Hz tick).

Each recorded frame holds the observation the expert saw (camera, LiDAR pseudo-image,
measurements, target point, command), the privileged labels of that instant (segmentations,
light state, stop sign, stop line; with ``extra_labels`` also depth, object boxes, the object
density map and the junction flag), the expert's *clean* control and hazard flags, and the ego
pose (rear axle, world frame). ``waypoints`` of frame t are the recorded poses of frames
t+1 … t+4 (+0.5 … +2.0 s) in frame t's ego frame, so the last four frames of an episode (which
have no complete future) are not stored. Sensors are rendered only on recorded frames. For
offline RL each frame also holds the ``action`` executed at its step and the ``reward`` the env
paid over the steps from it to the next recorded frame (dataset format version 3).

Options the field uses: DART-style noise on the *executed* controls (``noise``) while the labels
stay the clean expert's, an imperfect expert that occasionally runs a light or a stop sign
(``rule_violation_rate``), and *recovery views* (``recovery_rate``, after TransFuser++'s
shift/rotation augmentation): a frame observed from the ego pose shifted sideways by up to
``recovery_shift`` and rotated by up to ``recovery_yaw``. Its camera, LiDAR and every
pose-dependent label (segmentations, stop line, target point, and the ``waypoints``: the expert's
true future in the shifted frame, which so lead back to where the expert drives) are those of the
shifted pose, rendered exactly; the light and stop-sign states, the measurements, the expert's
control and ``pose`` stay the true ones. A CARLA stack can only warp one camera image for this;
here the renderer draws any pose.

On-policy relabelling (``policy``, DAgger): a trained checkpoint drives instead of the expert,
β-mixed with it (:mod:`pcsg_bench.expert.on_policy`); the expert shadows the episode and labels
every recorded state *from that state* (:mod:`pcsg_bench.expert.labeller`): ``waypoints`` are
its next 2 s from there, ``control`` and ``hazards`` its own. With ``critical_only`` only the
states where the learner's decision departs from the expert's are kept (DA-RB). Each episode's
metadata records who drove (``policy``) and how often the expert's control was executed.

Episodes are planned deterministically from the seed (episode k: the suite's k-th route of the
chosen towns, cycling, with seed ``seed * 1_000_003 + k``). Workers (local processes, or Ray
tasks with ``backend="ray"``, :mod:`pcsg_bench.core.parallel`) record and encode disjoint
episodes; the collection's process stores each atomically through
:class:`pcsg_bench.dataset.DatasetWriter` as it arrives, so a collection killed at any point
resumes (``resume=True``) without losing or duplicating an episode and ends equal to an
uninterrupted one, whatever the backend and the number of workers.

A resume may extend a collection (more ``episodes`` or ``frames``) but never shrink it: when the
dataset already holds episodes that a smaller ``episodes``/``frames`` would leave out, it is
refused with a ``ValueError`` (nothing is deleted). The plan is generated lazily, a few episodes
per worker at a time, so a huge ``episodes`` costs no memory before recording starts. While it
runs, a collection holds the exclusive lock of its folder
(:func:`~pcsg_bench.core.locks.output_lock`).
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import asdict, dataclass
from itertools import count, islice
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pcsg_bench.core.bounds import MAX_EPISODES, MAX_FRAMES, check_at_most
from pcsg_bench.core.parallel import ParallelConfig, TaskRunner
from pcsg_bench.core.resume_note import note_nothing_to_resume

if TYPE_CHECKING:
    from pcsg_bench.dataset import DatasetWriter, EncodedEpisode

__all__ = [
    "CollectConfig",
    "EpisodePlan",
    "collect",
    "iter_episode_plans",
    "plan_episodes",
    "record_episode",
]

RECORD_EVERY = 5  # env steps per recorded frame (10 Hz / 5 = 2 Hz)
N_WAYPOINTS = 4  # +0.5 ... +2.0 s
ENV_HZ = 10.0  # PCSGUrban-v0's step rate
SEED_STRIDE = 1_000_003  # episode k of a collection with seed n has reset seed n × stride + k
NOISE_STREAM = 7  # the DART noise generator of an episode is seeded with (reset seed, this)
RECOVERY_STREAM = 11  # the recovery views' generator: (reset seed, this)
PLAN_CHUNK_PER_WORKER = 8  # episodes planned (and queued) per worker at a time: bounded memory
EPISODE_ID = re.compile(r"^e(\d+)-")  # the plan index at the front of an episode id
# Recovery views stay within a lane's reach of the true pose: farther, the labels (the light and
# stop sign of the true lane) would no longer be those of what the camera shows.
MAX_RECOVERY_SHIFT = 2.0  # [m]
# The recorder's private per-frame flags (not dataset features).
_RECOVERY, _CRITICAL = "_recovery", "_critical"
MAX_RECOVERY_YAW = 30.0  # [deg]


@dataclass(frozen=True)
class CollectConfig:
    """A data collection.

    Attributes:
        out: Dataset directory.
        suite: Route suite to drive.
        towns: Only routes of these towns (``None``: every town of the suite).
        episodes: Number of episodes (exclusive with ``frames``).
        frames: Stop once this many frames are recorded (the dataset keeps the first episodes,
            in plan order, that reach it).
        sensors: Sensor preset name (a key of ``pcsg_bench.envs.sensors.SENSOR_PRESETS``).
        workers: Episodes recorded at once [-]: local worker processes, or Ray tasks in flight;
            unset: 1 locally, every CPU of the Ray cluster.
        backend: Where the episodes are driven: ``local`` (processes on this machine) or
            ``ray`` (one Ray task per episode; ``pip install "pcsg-bench[ray]"``).
        ray_address: Ray cluster to connect to (``auto``, ``HOST:PORT``); unset: ``RAY_ADDRESS``
            if set, else a local Ray instance for the collection (ray backend only).
        seed: Collection seed (episode seeds derive from it).
        noise: DART noise: standard deviation of the Gaussian added to the executed steer and
            throttle [action units]; 0 disables it.
        rule_violation_rate: Probability that the expert ignores a junction's light or stop sign.
        drop_infractions: Do not keep episodes in which the expert committed an infraction.
        resume: Continue an interrupted collection in ``out``.
        vehicle_density: Background vehicles per lane-km (``None``: the env default).
        pedestrian_density: Pedestrians per sidewalk-km (``None``: the env default).
        extra_labels: Also record the extra labels ``depth``, ``boxes``, ``density_map`` and
            ``is_junction`` (``docs/contracts.md`` §Labels; TransFuser+ and InterFuser targets).
        recovery_rate: Fraction of the recorded frames observed from a recovery view: the
            ego pose shifted sideways and rotated, the sensors and every pose-dependent label
            (waypoints, target point, segmentations, stop line) in that view [-]; 0 = none,
            TransFuser++ uses 0.5.
        recovery_shift: A recovery view's sideways shift of the rear axle is uniform in
            ± this [m].
        recovery_yaw: Its rotation is uniform in ± this [deg].
        policy: Checkpoint directory of a learner that drives instead of the expert (on-policy
            relabelling: the expert labels the learner's states); None = the expert drives.
        policy_agent: The agent that drives ``policy`` (a registered name, e.g. "pcsg").
        beta: With ``policy``: probability per step that the expert's control is executed
            instead of the learner's (DAgger's β) [-].
        critical_only: With ``policy``: keep only the critical states, where the learner's
            brake or desired speed departs from the expert's (DA-RB) [bool].
        critical_speed: Desired-speed difference above which a state is critical [m/s].
    """

    out: str
    suite: str = "training"
    towns: tuple[str, ...] | None = None
    episodes: int | None = None
    frames: int | None = None
    sensors: str = "small"
    workers: int | None = None
    backend: str = "local"
    ray_address: str | None = None
    seed: int = 0
    noise: float = 0.0
    rule_violation_rate: float = 0.0
    drop_infractions: bool = False
    resume: bool = False
    vehicle_density: float | None = None
    pedestrian_density: float | None = None
    extra_labels: bool = False
    recovery_rate: float = 0.0
    recovery_shift: float = 1.0
    recovery_yaw: float = 5.0
    policy: str | None = None
    policy_agent: str = "pcsg"
    beta: float = 0.0
    critical_only: bool = False
    critical_speed: float = 1.0

    def __post_init__(self) -> None:
        from pcsg_bench.envs.sensors import get_sensor_preset
        from pcsg_bench.envs.suites import get_suite

        if (self.episodes is None) == (self.frames is None):
            raise ValueError("give exactly one of episodes or frames")
        if self.episodes is not None and self.episodes <= 0:
            raise ValueError(f"episodes must be positive, got {self.episodes}")
        if self.frames is not None and self.frames <= 0:
            raise ValueError(f"frames must be positive, got {self.frames}")
        check_at_most("episodes", self.episodes or 0, MAX_EPISODES)
        check_at_most("frames", self.frames or 0, MAX_FRAMES)
        self.parallel()  # checks workers, backend and ray_address
        if not 0.0 <= self.noise <= 1.0:
            raise ValueError(f"noise must be in [0, 1] (action units), got {self.noise}")
        if not 0.0 <= self.rule_violation_rate <= 1.0:
            raise ValueError(
                f"rule_violation_rate must be in [0, 1], got {self.rule_violation_rate}"
            )
        if not 0.0 <= self.recovery_rate <= 1.0:
            raise ValueError(f"recovery_rate must be in [0, 1], got {self.recovery_rate}")
        if not 0.0 <= self.recovery_shift <= MAX_RECOVERY_SHIFT:
            raise ValueError(
                f"recovery_shift must be in [0, {MAX_RECOVERY_SHIFT}] m, got {self.recovery_shift}"
            )
        if not 0.0 <= self.recovery_yaw <= MAX_RECOVERY_YAW:
            raise ValueError(
                f"recovery_yaw must be in [0, {MAX_RECOVERY_YAW}] deg, got {self.recovery_yaw}"
            )
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {self.beta}")
        if self.policy is None and (self.beta > 0 or self.critical_only):
            raise ValueError("beta and critical_only need a policy (a checkpoint to drive)")
        if self.policy is not None:
            object.__setattr__(self, "policy", os.fspath(self.policy))
            if not Path(self.policy).is_dir():
                raise ValueError(f"policy checkpoint not found: {self.policy}")
        if not self.critical_speed > 0:
            raise ValueError(f"critical_speed must be > 0 m/s, got {self.critical_speed}")
        get_sensor_preset(self.sensors)
        suite = get_suite(self.suite)
        if self.towns is not None:
            unknown = [t for t in self.towns if t not in suite.towns]
            if unknown:
                raise ValueError(
                    f"suite {self.suite!r} has no routes in {unknown}; its towns: {suite.towns}"
                )

    def parallel(self) -> ParallelConfig:
        """Where and how many episodes are recorded at once."""
        return ParallelConfig(
            backend=self.backend,
            workers=self.workers,
            ray_address=self.ray_address,
            task_name="pcsg-bench collect",
        )

    def data_config(self) -> dict:
        """The settings that determine the data (stored in the dataset; where and how many
        episodes run at once, resume and the size excluded)."""
        d = asdict(self)
        for key in ("out", "workers", "backend", "ray_address", "resume", "episodes", "frames"):
            d.pop(key)
        d["towns"] = list(self.towns) if self.towns is not None else None
        return d


@dataclass(frozen=True)
class EpisodePlan:
    """One planned episode.

    Attributes:
        index: Position in the plan.
        episode_id: File-safe id (``e000007-town01-like-0007-s7``).
        route_id: Route id in the suite.
        seed: Reset seed.
    """

    index: int
    episode_id: str
    route_id: str
    seed: int


def iter_episode_plans(config: CollectConfig, start: int = 0) -> Iterator[EpisodePlan]:
    """Episodes ``start``, ``start + 1``, … of a collection's deterministic plan (endless, lazy)."""
    from pcsg_bench.envs.suites import get_suite

    suite = get_suite(config.suite)
    ids = [r.route_id for r in suite.routes if config.towns is None or r.town in config.towns]
    for k in count(start):
        route_id = ids[k % len(ids)]
        seed = config.seed * SEED_STRIDE + k
        safe = re.sub(r"[^A-Za-z0-9_-]+", "-", route_id)
        yield EpisodePlan(k, f"e{k:06d}-{safe}-s{seed}", route_id, seed)


def plan_episodes(config: CollectConfig, count: int, start: int = 0) -> list[EpisodePlan]:
    """Episodes ``start`` … ``start + count - 1`` of a collection's deterministic plan."""
    return list(islice(iter_episode_plans(config, start), count))


def _ego_pose(world) -> np.ndarray:
    rx, ry = world.ego.rear_axle
    return np.array([rx, ry, world.ego.heading], dtype=np.float64)


def _on_policy_driver(config: CollectConfig, expert, seed: int):
    """The learner-driven :class:`OnPolicyDriver` of an episode, or None when the expert drives."""
    if config.policy is None:
        return None
    from pcsg_bench.agents.registry import make_agent
    from pcsg_bench.expert.labeller import ExpertLabeller
    from pcsg_bench.expert.on_policy import OnPolicyDriver

    learner = make_agent(config.policy_agent, checkpoint=config.policy)
    return OnPolicyDriver(
        learner,
        ExpertLabeller(expert),
        beta=config.beta,
        seed=seed,
        critical_speed=config.critical_speed,
    )


@contextmanager
def _ego_at(ego, pose: np.ndarray) -> Iterator[None]:
    """Place the ego's rear axle at ``pose`` (x, y, heading) for the block, then put it back."""
    position, heading = ego.position, ego.heading
    offset = ego.spec.rear_axle_offset
    ego.heading = float(pose[2])
    ego.position = np.array(pose[:2], dtype=np.float64) + offset * np.array(
        [math.cos(pose[2]), math.sin(pose[2])]
    )
    try:
        yield
    finally:
        ego.position, ego.heading = position, heading


def _reframed(point: np.ndarray, pose: np.ndarray, view: np.ndarray) -> np.ndarray:
    """An ego-frame point of ``pose`` in the ego frame of ``view`` (float32, as observed)."""
    from pcsg_bench.envs.road.frame import ego_to_world, world_to_ego
    from pcsg_bench.envs.urban_env import TARGET_RANGE

    world = ego_to_world(np.asarray(point, np.float64)[None], pose[:2], float(pose[2]))
    moved = world_to_ego(world, view[:2], float(view[2]))[0]
    return np.clip(moved, -TARGET_RANGE, TARGET_RANGE).astype(np.float32)


class _FrameRecorder:
    """The action and step hooks of one recorded episode (:func:`pcsg_bench.rollout.run_episode`).

    Before every step it records the frame the expert saw (every ``RECORD_EVERY``-th step) with
    the expert's clean control and hazard flags, then returns the control to execute: the clean
    one plus DART noise when ``config.noise`` > 0 (recorded as the frame's ``action``). After
    every step it adds the reward the env paid to the last recorded frame, so a frame's
    ``reward`` is what the simulation paid from it to the next frame.

    Args:
        config: The collection (noise, sensor preset).
        expert: The expert driving the episode (its hazard flags are recorded).
        seed: The episode's reset seed (seeds the noise).
    """

    def __init__(self, config: CollectConfig, expert, seed: int, driver=None) -> None:
        from pcsg_bench.envs.sensors.suite import SensorSuite

        self.config = config
        self.expert = expert
        self.driver = driver  # an OnPolicyDriver: the expert labels each state from there
        self.sensors = SensorSuite(config.sensors)
        self.noise_rng = np.random.default_rng([seed, NOISE_STREAM])
        self.view_rng = np.random.default_rng([seed, RECOVERY_STREAM])
        self.frames: list[dict] = []
        self.poses: list[np.ndarray] = []  # the ego's true poses
        self.view_poses: list[np.ndarray] = []  # the poses the frames were observed from
        self._step = 0

    def on_action(self, env, obs: dict, clean: np.ndarray) -> np.ndarray:
        """Record the frame if it is due; return the executed (noisy, clipped) control."""
        executed = clean.astype(np.float64)
        if self.config.noise > 0:
            executed[0] += self.noise_rng.normal(0.0, self.config.noise)
            executed[1] += self.noise_rng.normal(0.0, self.config.noise)
        executed = np.clip(executed, [-1, 0, 0], [1, 1, 1])
        if self._step % RECORD_EVERY == 0:
            self._record(env.unwrapped, obs, clean, executed)
        self._step += 1
        return executed

    def on_step(self, env, obs: dict, info: dict) -> None:
        """Add the reward the step paid to the frame it follows (``info["rewards"]`` sums to it).

        Called after the reset too, before any frame: that info pays nothing.
        """
        if self.frames:
            self.frames[-1]["reward"] += sum(info["rewards"].values())

    def _record(self, base, obs: dict, clean: np.ndarray, executed: np.ndarray) -> None:
        frame = dict(obs)
        pose = _ego_pose(base.world)
        view = self._view_pose(pose)
        with _ego_at(base.world.ego, view) if view is not pose else nullcontext():
            frame.update(self.sensors.observe(base.world))
            frame.update(
                self.sensors.labels(base.world, base.criteria, extra=self.config.extra_labels)
            )
        if view is not pose:
            frame["target_point"] = _reframed(obs["target_point"], pose, view)
        frame[_RECOVERY] = view is not pose
        if self.driver is not None:
            labels = self.driver.labeller.waypoints()  # the expert's 2 s from this state
            frame["waypoints"] = _reframed(labels, pose, view) if view is not pose else labels
            frame[_CRITICAL] = self.driver.critical
            clean = self.driver.expert_control
        frame["control"] = clean.astype(np.float32)
        frame["hazards"] = self.expert.hazards.copy()
        frame["pose"] = pose.astype(np.float32)
        frame["action"] = executed.astype(np.float32)
        frame["reward"] = 0.0  # the rewards of this and the next steps, until the next frame
        self.frames.append(frame)
        self.poses.append(pose)
        self.view_poses.append(view)

    def _view_pose(self, pose: np.ndarray) -> np.ndarray:
        """``pose`` itself, or (at ``recovery_rate``) a recovery view of it: shifted, rotated."""
        c = self.config
        # Three draws per frame whatever the outcome: the views do not depend on earlier ones.
        u, shift, yaw = self.view_rng.uniform(-1.0, 1.0, size=3)
        if 0.5 * (u + 1.0) >= c.recovery_rate:
            return pose
        heading = float(pose[2])
        left = np.array([-math.sin(heading), math.cos(heading)])
        x, y = pose[:2] + shift * c.recovery_shift * left
        return np.array([x, y, heading + math.radians(yaw * c.recovery_yaw)])

    def kept_frames(self) -> list[dict]:
        """The frames kept, each with its ``waypoints`` (and the recorder's private flags)."""
        if self.driver is not None:  # labelled by the expert when recorded: all complete
            return [f for f in self.frames if f[_CRITICAL] or not self.config.critical_only]
        return self._frames_with_a_future()

    def _frames_with_a_future(self) -> list[dict]:
        """Without a driver, frame t's waypoints are the recorded poses of frames t+1 … t+4."""
        from pcsg_bench.envs.road.frame import world_to_ego

        kept = []
        for i in range(max(len(self.frames) - N_WAYPOINTS, 0)):
            pose = self.view_poses[i]  # a recovery view's labels lead back to the true future
            future = np.array([p[:2] for p in self.poses[i + 1 : i + 1 + N_WAYPOINTS]])
            self.frames[i]["waypoints"] = world_to_ego(
                future, (pose[0], pose[1]), float(pose[2])
            ).astype(np.float32)
            kept.append(self.frames[i])
        return kept


def record_episode(config: CollectConfig, plan: EpisodePlan) -> tuple[dict[str, np.ndarray], dict]:
    """Drive one planned episode with the expert and return its frames and metadata.

    Returns:
        ``(frames, meta)`` ready for :meth:`DatasetWriter.write_episode`.
    """
    import gymnasium as gym

    import pcsg_bench  # noqa: F401  (registers the env)
    from pcsg_bench.dataset import dataset_features, stack_frames
    from pcsg_bench.expert.autopilot import Expert
    from pcsg_bench.rollout import run_episode

    expert = Expert(violation_rate=config.rule_violation_rate, seed=plan.seed)
    driver = _on_policy_driver(config, expert, plan.seed)
    env = gym.make(
        "PCSGUrban-v0",
        suite=config.suite,
        route=plan.route_id,
        vehicle_density=config.vehicle_density,
        pedestrian_density=config.pedestrian_density,
        sensors=driver.sensors if driver is not None else None,  # a learner sees every step
    )
    recorder = _FrameRecorder(config, expert, plan.seed, driver)
    try:
        result = run_episode(
            env,
            driver or expert,
            plan.seed,
            on_step=recorder.on_step,
            on_action=recorder.on_action,
            reraise=True,
        )
    finally:
        env.close()
    features = dataset_features(config.sensors, extra_labels=config.extra_labels, rewards=True)
    kept = recorder.kept_frames()
    private = (_RECOVERY, _CRITICAL)
    frames = stack_frames(
        [{k: v for k, v in f.items() if k not in private} for f in kept], features
    )
    summary = result.summary
    meta = {
        "town": env.unwrapped.route.town,
        "route": plan.route_id,
        "seed": plan.seed,
        "index": plan.index,
        "status": summary["status"],
        "route_completion": summary["route_completion"],
        "route_length": summary["route_length"],
        "infractions": {
            k: int(v) for k, v in summary["infractions"].items() if k != "outside_route_lanes"
        },
        "outside_route_lanes_pct": summary["outside_route_lanes_pct"],
        "steps": result.steps,
    }
    if config.recovery_rate > 0:
        meta["recovery_frames"] = sum(bool(f[_RECOVERY]) for f in kept)
    if driver is not None:
        meta["policy"] = {
            "agent": config.policy_agent,
            "checkpoint": config.policy,
            "beta": config.beta,
            "expert_steps": driver.expert_steps,
            "critical_frames": sum(bool(f[_CRITICAL]) for f in recorder.frames),
            "recorded_frames": len(recorder.frames),
        }
    return frames, meta


@dataclass(frozen=True)
class RecordedEpisode:
    """A recorded episode as a worker returns it, ready for :meth:`DatasetWriter.store`.

    Attributes:
        index: Its position in the plan.
        encoded: Its validated, encoded file.
    """

    index: int
    encoded: EncodedEpisode


def _record_task(args: tuple[CollectConfig, EpisodePlan]) -> RecordedEpisode:
    """Record and encode one episode (in a worker); the collection's process stores it.

    Nothing is written here, so a worker that dies mid-episode leaves nothing behind, and Ray
    workers need no access to the dataset folder.
    """
    from pcsg_bench.dataset import dataset_features, encode_episode

    config, plan = args
    frames, meta = record_episode(config, plan)
    features = dataset_features(config.sensors, extra_labels=config.extra_labels, rewards=True)
    encoded = encode_episode(plan.episode_id, frames, meta, features, config.drop_infractions)
    return RecordedEpisode(plan.index, encoded)


def _init_worker() -> None:
    # One thread per worker: the processes are the parallelism.
    os.environ["OMP_NUM_THREADS"] = "1"


def collect(config: CollectConfig, progress: bool = True) -> dict:
    """Run a collection (or resume one) and return the dataset's ``info.json`` document.

    Raises:
        FileExistsError: ``out`` already holds a dataset and ``resume`` is False.
        OutputLockedError: another collection is writing into ``out``.
        ValueError: ``resume`` with fewer ``episodes``/``frames`` than ``out`` already holds.
    """
    from pcsg_bench.core.locks import output_lock

    with output_lock(config.out, "collection") as out:
        return _collect_locked(config, out, progress)


def _collect_locked(config: CollectConfig, out: Path, progress: bool) -> dict:
    """The body of :func:`collect`, run while holding the lock of ``out``."""
    from tqdm import tqdm

    from pcsg_bench.core.locks import LOCK_FILES
    from pcsg_bench.dataset import DatasetWriter
    from pcsg_bench.expert.autopilot import EXPERT_VERSION

    holds = any(p.name not in LOCK_FILES for p in out.iterdir())
    if holds and not config.resume:
        raise FileExistsError(
            f"{out} is not empty: pass --resume to continue that collection, or choose --out"
        )
    if config.resume and not holds:
        note_nothing_to_resume(out, "collection")
    writer = DatasetWriter(
        out,
        env_id="PCSGUrban-v0",
        sensor_preset=config.sensors,
        fps=ENV_HZ / RECORD_EVERY,
        expert_version=EXPERT_VERSION,
        config=config.data_config(),
        drop_infractions=config.drop_infractions,
        extra_labels=config.extra_labels,
        rewards=True,
    )
    done = writer.completed_episodes()
    frames_done = _frames_done(out, done)
    _check_not_shrinking(config, out, frames_done)
    recorder = _Recorder(config, writer, TaskRunner(config.parallel(), _init_worker))
    bar = tqdm(desc="episodes", unit="ep", disable=not progress, file=sys.stderr)
    try:
        with recorder.runner:
            if config.episodes is not None:
                _collect_episodes(config, recorder, done, frames_done, bar)
            else:
                _collect_frames(config, recorder, done, frames_done, bar)
    finally:
        bar.close()
    info = writer.finalize()
    writer.close()
    return info


def _frames_done(out: Path, done: set[str]) -> dict[str, int]:
    """Frames of every completed episode of a resumed collection (0 if it was dropped)."""
    from pcsg_bench.dataset.storage import read_episode_record

    frames_done = {}
    for eid in done:
        path = out / "episodes" / f"{eid}.npz"
        if path.exists():
            frames_done[eid] = int(read_episode_record(path)["meta"]["n_frames"])
        else:
            frames_done[eid] = 0  # dropped for infractions
    return frames_done


def _check_not_shrinking(config: CollectConfig, out: Path, frames_done: dict[str, int]) -> None:
    """Refuse a resume whose smaller ``episodes``/``frames`` would leave recorded episodes out.

    With ``frames``, the plan's contiguous prefix of recorded episodes that already reaches the
    target fixes the cut; a recorded episode after it would be deleted as surplus. That is
    refused only for a dataset that was finished (``info.json``) with those episodes: the
    surplus of parallel workers in a crashed run of the same target is removed as usual.
    """
    from pcsg_bench.dataset.storage import INFO_FILE

    if config.frames is not None and not (out / INFO_FILE).is_file():
        return
    by_index = {int(m[1]): n for eid, n in frames_done.items() if (m := EPISODE_ID.match(eid))}
    if not by_index:
        return
    last = max(by_index)
    if config.episodes is not None:
        keep = config.episodes
        what = f"--episodes {config.episodes}"
    else:
        total, keep = 0, None
        for k in count():
            if k not in by_index:
                return  # not reached yet: the collection goes on from the first gap
            total += by_index[k]
            if total >= config.frames:
                keep = k + 1
                break
        what = f"--frames {config.frames}"
    if last >= keep:
        raise ValueError(
            f"cannot resume {out}: it already holds {len(by_index)} episodes "
            f"({sum(by_index.values())} frames, up to plan episode {last}), more than {what} "
            "keeps; resume with at least as many, or choose another --out"
        )


@dataclass(frozen=True)
class _Recorder:
    """Records planned episodes on the runner's workers and stores each as it arrives."""

    config: CollectConfig
    writer: DatasetWriter
    runner: TaskRunner

    def record(self, todo: list[EpisodePlan]) -> Iterator[tuple[int, str, int]]:
        """Record ``todo``: ``(plan index, episode id, frames)`` of each, as they are stored."""
        jobs = [(self.config, p) for p in todo]
        for done in self.runner.map_unordered(_record_task, jobs):
            self.writer.store(done.encoded, overwrite=True)
            yield done.index, done.encoded.episode_id, done.encoded.n_frames


def _collect_episodes(
    config: CollectConfig, recorder: _Recorder, done: set[str], frames_done: dict[str, int], bar
) -> None:
    """Record the plan's first ``episodes`` episodes (those not ``done`` yet), chunk by chunk.

    The plan is drawn lazily, ``PLAN_CHUNK_PER_WORKER`` episodes per worker at a time, so memory
    does not grow with ``episodes``; every episode is written on its own, so the chunking does
    not change the dataset.
    """
    bar.total = config.episodes
    chunk = recorder.runner.workers * PLAN_CHUNK_PER_WORKER
    plans = islice(iter_episode_plans(config), config.episodes)
    while batch := list(islice(plans, chunk)):
        todo = [p for p in batch if p.episode_id not in done]
        bar.update(len(batch) - len(todo))
        for _index, eid, n in recorder.record(todo):
            frames_done[eid] = n
            bar.update(1)
            bar.set_postfix(frames=sum(frames_done.values()))


def _collect_frames(
    config: CollectConfig, recorder: _Recorder, done: set[str], frames_done: dict[str, int], bar
) -> None:
    """Record episodes in plan order until the plan's first episodes hold ``frames`` frames."""
    target = config.frames
    batch = recorder.runner.workers * 2
    start = 0
    by_index: dict[int, int] = {}
    ids: dict[int, str] = {}
    while True:
        plans = plan_episodes(config, batch, start)
        for p in plans:
            ids[p.index] = p.episode_id
            if p.episode_id in done:
                by_index[p.index] = frames_done[p.episode_id]
        todo = [p for p in plans if p.episode_id not in done]
        for index, eid, n in recorder.record(todo):
            frames_done[eid] = n
            by_index[index] = n
            bar.update(1)
            bar.set_postfix(frames=sum(by_index.values()))
        start += batch
        total, cut = 0, None
        for k in range(start):
            total += by_index.get(k, 0)
            if total >= target:
                cut = k
                break
        if cut is not None:
            break
    # Episodes planned after the one that reached the target are surplus: remove them so that the
    # dataset is the same whatever the timing of the workers.
    root = Path(config.out) / "episodes"
    for k, eid in ids.items():
        if k > cut:
            for path in (root / f"{eid}.npz", root / f"{eid}.dropped.json"):
                if path.exists():
                    path.unlink()
