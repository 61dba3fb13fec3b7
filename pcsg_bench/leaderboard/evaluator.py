"""The leaderboard evaluator behind ``pcsg-bench evaluate``.

Runs an agent on every route × evaluation seed of a suite and writes ``DIR/results.json`` in the
CARLA leaderboard 1.0 layout (plus per-seed and aggregated blocks) after every route, so an
interrupted evaluation resumes where it stopped (``resume=True``) and ends with the same records
as an uninterrupted one. A route whose agent raises is recorded as failed with the error and the
evaluation goes on. With ``video=True`` an mp4 of the debug view is written per route.

Evaluation seed ``k`` of route ``i`` resets the env with seed ``1000 * k + i``: the same seeds give
the same records (wall-clock durations aside), whatever the number of workers.

``results.json`` records the :data:`~pcsg_bench.core.benchmark_version.BENCHMARK_VERSION` it was
written with; resuming a file of another benchmark version is refused (its records were driven
in a different simulated world and cannot be mixed with new ones), as is resuming a file whose
scores do not match its infractions (:func:`~pcsg_bench.leaderboard.results.load_results`).

Every evaluation has a leaderboard label (``EvalConfig.label``, by default the agent's name plus
the checkpoint's name, :func:`run_label`), recorded in ``meta.label`` with the checkpoint as
given, resolved and hashed (``meta.checkpoint``, :mod:`pcsg_bench.leaderboard.labels`).

Resuming cannot lose or mix records. ``meta.plan`` of ``results.json`` records the full plan
(:func:`eval_plan`: suite, route ids, seed count, agent, label, checkpoint path and content
hash, benchmark version). A resume may *extend* the plan (more seeds, more routes of the same
suite) and keeps every earlier record; any other difference is refused with a one-line ``ValueError``
naming it, and so is a plan that would leave out records already in the file (fewer seeds, a
subset of the routes): they are never dropped. Files written before ``meta.plan`` existed resume
as before, with the same rule that none of their records may fall outside the new plan; a plan
written before labels existed resumes under any label (it takes the new one).

While it runs, an evaluation holds the exclusive lock of its output folder
(:func:`~pcsg_bench.core.locks.output_lock`): a second evaluation into the same folder fails at
once with :class:`~pcsg_bench.core.locks.OutputLockedError`.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import uuid
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from pcsg_bench.agents.creep import CREEP_AGENTS, CreepConfig
from pcsg_bench.agents.pretrained import DEFAULT_CHECKPOINTS, pretrained_checkpoint
from pcsg_bench.core.parallel import ParallelConfig, TaskRunner
from pcsg_bench.envs.criteria import CriteriaConfig
from pcsg_bench.leaderboard.records import RouteRecord

__all__ = ["MAX_EVAL_SEEDS", "EvalConfig", "eval_plan", "evaluate", "plan_runs", "run_label"]

ENV_ID = "PCSGUrban-v0"

MAX_EVAL_SEEDS = 1000
"""Most evaluation seeds of one evaluation: the plan and its records are held in memory."""


@dataclass(frozen=True, kw_only=True)
class EvalConfig:
    """An evaluation.

    Built from keyword arguments only: ``routes`` has a default, ``agent`` and ``out`` have none.

    Attributes:
        routes: Route suite: a registered name (``town05-long-like``, ``town05-short-like``,
            ``smoke``, ...) or a suite file.
        agent: Agent name (``expert``, ``random``, ``no-rules``, ``pcsg``...) or ``module:Class``.
        out: Output directory (``results.json``, ``videos/``).
        seeds: Number of evaluation seeds (0 … seeds-1), at most :data:`MAX_EVAL_SEEDS` (1000).
        checkpoint: Checkpoint directory for learned agents; unset for an agent of
            :data:`~pcsg_bench.agents.pretrained.DEFAULT_CHECKPOINTS` (``pcsg``): the shipped one
            (``pcsg-small``, hash-checked).
        workers: Route runs driven at once [-]: local worker processes, or Ray tasks in flight;
            unset: 1 locally, every CPU of the Ray cluster.
        backend: Where the route runs are driven: ``local`` (processes on this machine) or
            ``ray`` (one Ray task per route run; ``pip install "pcsg-bench[ray]"``).
        ray_address: Ray cluster to connect to (``auto``, ``HOST:PORT``); unset: ``RAY_ADDRESS``
            if set, else a local Ray instance for the evaluation (ray backend only).
        resume: Skip the route × seed runs already in ``out/results.json`` (the plan may only
            be extended: more seeds or routes).
        video: Write an mp4 per route × seed.
        route_ids: Only these routes of the suite (``None``: all).
        agent_kwargs: Extra keyword arguments for the agent's constructor.
        creep: Drive with the creeping rule: after 45 s standing with nothing ahead, creep on
            at 2 m/s (``pcsg_bench.agents.creep``). For pcsg, late_fusion, transfuser,
            geometric_fusion and transfuser_plus; recorded in ``meta.plan``.
        label: Leaderboard label of the run; by default (None) the agent's name, plus ``@`` and the
            checkpoint's folder name when there is one (``pcsg@best``).
        blocked_time: The agent-blocked timeout [s]: a route ends "blocked" after the ego
            stood this long; None: the leaderboard's 180 s (``CriteriaConfig.blocked_time``).
            Another value makes the scores another benchmark's (recorded in ``meta.plan``):
            the smoke reproduction shortens it so that untrained models fail in seconds.
    """

    routes: str = "town05-long-like"
    agent: str
    out: str
    seeds: int = 1
    checkpoint: str | None = None
    workers: int | None = None
    backend: str = "local"
    ray_address: str | None = None
    resume: bool = False
    video: bool = False
    route_ids: tuple[str, ...] | None = None
    agent_kwargs: dict = field(default_factory=dict)
    creep: bool = False
    label: str | None = None
    blocked_time: float | None = None

    def __post_init__(self) -> None:
        from pcsg_bench.envs.suites import get_suite
        from pcsg_bench.leaderboard.labels import check_label

        if self.label is not None:
            check_label(self.label)

        suite = get_suite(self.routes)  # raises with the valid names
        if self.route_ids is not None:
            for rid in self.route_ids:
                suite.spec(rid)
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise ValueError(f"seeds must be an integer >= 1, got {self.seeds!r}")
        if self.seeds > MAX_EVAL_SEEDS:
            raise ValueError(
                f"seeds must be at most {MAX_EVAL_SEEDS} (one evaluation holds its plan and "
                f"records in memory), got {self.seeds}; split it into several evaluations"
            )
        self.parallel()  # checks workers, backend and ray_address
        if self.blocked_time is not None and not (
            math.isfinite(self.blocked_time) and self.blocked_time > 0
        ):
            raise ValueError(f"blocked_time must be finite and > 0 [s], got {self.blocked_time!r}")
        if self.creep_config() is not None and self.agent not in CREEP_AGENTS:
            raise ValueError(
                f"creep drives the checkpoint agents {list(CREEP_AGENTS)} only, not {self.agent!r}"
            )
        if self.checkpoint is None and self.agent in DEFAULT_CHECKPOINTS:
            shipped = pretrained_checkpoint(DEFAULT_CHECKPOINTS[self.agent])
            object.__setattr__(self, "checkpoint", str(shipped))  # frozen: resolve, not reassign
        if self.checkpoint is not None and not Path(self.checkpoint).exists():
            raise FileNotFoundError(f"checkpoint {self.checkpoint} does not exist")

    def parallel(self) -> ParallelConfig:
        """Where and how many route runs are driven at once."""
        return ParallelConfig(
            backend=self.backend,
            workers=self.workers,
            ray_address=self.ray_address,
            task_name="pcsg-bench evaluate",
        )

    def creep_config(self) -> CreepConfig | None:
        """The agent's creeping rule: ``agent_kwargs["creep"]`` when given (Python callers'
        own thresholds), else the defaults with ``creep``, else None."""
        given = self.agent_kwargs.get("creep")
        if given is not None:
            return given
        return CreepConfig() if self.creep else None

    def agent_arguments(self) -> dict:
        """Constructor arguments of the agent."""
        kwargs = dict(self.agent_kwargs)
        creep = self.creep_config()
        if creep is not None:
            kwargs["creep"] = creep
        if self.checkpoint is not None:
            kwargs["checkpoint"] = self.checkpoint
        return kwargs


@dataclass(frozen=True)
class Run:
    """One route × seed of an evaluation."""

    index: int
    route_id: str
    route_index: int
    seed_index: int

    @property
    def reset_seed(self) -> int:
        """The env reset seed of this run."""
        return 1000 * self.seed_index + self.route_index


def _chosen_routes(config: EvalConfig) -> tuple[list[str], list[str]]:
    """The suite's route ids and the evaluated ones among them (suite order)."""
    from pcsg_bench.envs.suites import get_suite

    ids = list(get_suite(config.routes).route_ids)
    chosen = ids if config.route_ids is None else [r for r in ids if r in config.route_ids]
    return ids, chosen


def plan_runs(config: EvalConfig) -> list[Run]:
    """Every route × seed of an evaluation, in a fixed order (seed-major)."""
    ids, chosen = _chosen_routes(config)
    runs: list[Run] = []
    for k in range(config.seeds):
        for rid in chosen:
            runs.append(Run(len(runs), rid, ids.index(rid), k))
    return runs


def run_label(config: EvalConfig) -> str:
    """The leaderboard label of an evaluation: ``config.label``, else the default label.

    The default (:func:`~pcsg_bench.leaderboard.labels.default_label`) is the agent's name plus
    the checkpoint's name: a registered agent is named by its registry name; a ``module:Class``
    agent by its instance's ``name`` (:func:`~pcsg_bench.leaderboard.labels.agent_display_name`),
    so such an agent is built once here, in the calling process, to read it. A creeping run's
    default label ends in ``+creep`` (``pcsg@pcsg-small+creep``).

    Raises:
        ValueError: the agent cannot be built (unknown name, bad path, bad checkpoint).
    """
    from pcsg_bench.agents.registry import AGENTS, make_agent
    from pcsg_bench.leaderboard.labels import agent_display_name, default_label

    if config.label is not None:
        return config.label
    name = config.agent
    if name not in AGENTS:
        name = agent_display_name(
            config.agent, make_agent(config.agent, **config.agent_arguments())
        )
    label = default_label(name, config.checkpoint)
    # A creeping run is its own leaderboard row, not the same model's second evaluation.
    return label if config.creep_config() is None else f"{label}+creep"


def eval_plan(config: EvalConfig) -> dict[str, Any]:
    """The plan of an evaluation as recorded in ``results.json`` ``meta.plan``.

    Keys: ``suite``, ``route_ids`` (evaluated, suite order), ``seeds`` (count), ``agent``,
    ``label`` (:func:`run_label`), ``checkpoint`` (resolved path or ``None``), ``checkpoint_hash`` (:func:`~pcsg_bench.core.content_hash.content_hash` of its
    files, or ``None``), ``benchmark_version``, ``creep`` (the
    :class:`~pcsg_bench.agents.creep.CreepConfig` as a dict, or ``None``) and ``blocked_time``
    (``None``: the leaderboard's).
    """
    from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
    from pcsg_bench.core.content_hash import content_hash

    ckpt = config.checkpoint
    return {
        "suite": config.routes,
        "route_ids": _chosen_routes(config)[1],
        "seeds": config.seeds,
        "agent": config.agent,
        "label": run_label(config),
        "checkpoint": None if ckpt is None else str(Path(ckpt).resolve()),
        "checkpoint_hash": None if ckpt is None else content_hash(ckpt),
        "benchmark_version": BENCHMARK_VERSION,
        "creep": None if (creep := config.creep_config()) is None else asdict(creep),
        "blocked_time": config.blocked_time,
    }


#: Plan keys a resume must keep; ``seeds`` and ``route_ids`` may grow (:func:`_plan_differences`).
#: The label comes after the checkpoint: a default label changes with it, the cause is named first.
#: A plan written before ``creep`` or ``blocked_time`` existed reads them as None (those runs did
#: not creep and had the leaderboard's blocked timeout).
_FIXED_PLAN_KEYS = (
    "suite",
    "agent",
    "checkpoint",
    "checkpoint_hash",
    "label",
    "benchmark_version",
    "creep",
    "blocked_time",
)

#: Fixed keys that plans written before them lack: such a plan keeps any value (its file takes
#: the new one), since the rest of the plan already pins what the records are of.
_LATER_PLAN_KEYS = ("label",)


def _plan_differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """What in ``new`` is not the same as, or an extension of, the recorded plan ``old``."""
    diff = [
        f"{k} (results have {old.get(k)!r}, now {new[k]!r})"
        for k in _FIXED_PLAN_KEYS
        if old.get(k) != new[k] and (k in old or k not in _LATER_PLAN_KEYS)
    ]
    if isinstance(old.get("seeds"), int) and new["seeds"] < old["seeds"]:
        diff.append(f"seeds (results have {old['seeds']}, now fewer: {new['seeds']})")
    missing = [r for r in old.get("route_ids") or [] if r not in new["route_ids"]]
    if missing:
        diff.append(f"route_ids (now without {missing[:5]}{' ...' if len(missing) > 5 else ''})")
    return diff


# ------------------------------------------------------------------------------ workers
#: What a worker process keeps between the route runs of one evaluation: the config, the token
#: of the evaluation it belongs to, and (once built) the agent and its env.
_STATE: dict[str, Any] = {}


def _worker_init(config: EvalConfig, token: str, checkpoint_hash: str | None = None) -> None:
    """Prepare a worker for the evaluation ``token`` (kept when called again for it).

    Ray calls this before every task in a reused worker process: the agent and env built for
    an earlier run of the same evaluation are kept, those of another evaluation are dropped.
    ``checkpoint_hash`` is the content hash of the checkpoint the plan names; the worker's own
    copy must match it (on a cluster, every node reads the checkpoint at its own path).
    """
    if _STATE.get("token") == token:
        return
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    _STATE.clear()
    _STATE["config"], _STATE["token"] = config, token
    _STATE["checkpoint_hash"] = checkpoint_hash


def _agent_and_env(config: EvalConfig):
    if "agent" not in _STATE:
        import gymnasium as gym

        import pcsg_bench  # noqa: F401  (registers the env)
        from pcsg_bench.agents.registry import make_agent

        _check_checkpoint(config.checkpoint, _STATE.get("checkpoint_hash"))
        agent = make_agent(config.agent, **config.agent_arguments())
        criteria = CriteriaConfig()
        if config.blocked_time is not None:
            criteria = replace(criteria, blocked_time=config.blocked_time)
        env = gym.make(
            ENV_ID,
            suite=config.routes,
            sensors=getattr(agent, "sensors", None),
            render_mode="rgb_array" if config.video else None,
            criteria=criteria,
        )
        _STATE["agent"], _STATE["env"] = agent, env
    return _STATE["agent"], _STATE["env"]


def _check_checkpoint(path: str | None, expected: str | None) -> None:
    """Refuse to drive a checkpoint other than the one the evaluation was planned with.

    Raises:
        FileNotFoundError: This machine has no checkpoint at ``path``.
        ValueError: Its checkpoint at ``path`` has other content.
    """
    if path is None or expected is None:
        return
    import socket

    from pcsg_bench.core.content_hash import content_hash

    host = socket.gethostname()
    if not Path(path).exists():
        raise FileNotFoundError(
            f"checkpoint {path} does not exist on {host}: every Ray node needs it at the same "
            "path (a shared filesystem, or copy it there)"
        )
    if content_hash(path) != expected:
        raise ValueError(
            f"checkpoint {path} on {host} differs from the driver's (content hash): every node "
            "must read the same checkpoint"
        )


def _run_one(run: Run) -> dict:
    """Drive one route × seed; returns the record's JSON (and the video's bytes).

    It writes nothing into the output folder (the evaluation's process does), so a worker that
    dies mid-run leaves nothing behind, and Ray workers need no access to that folder.
    """
    from pcsg_bench.leaderboard.records import record_from_episode
    from pcsg_bench.rollout import run_episode

    config: EvalConfig = _STATE["config"]
    agent, env = _agent_and_env(config)
    with tempfile.TemporaryDirectory(prefix="pcsg-bench-video-") as tmp:
        writer = None
        if config.video:
            from pcsg_bench.envs.video import VideoWriter

            writer = VideoWriter(Path(tmp) / "route.mp4", fps=10)
        on_step = (lambda e, _o, _i: writer.add(e.render())) if writer is not None else None
        result = run_episode(env, agent, seed=run.reset_seed, route=run.route_id, on_step=on_step)
        video = None
        if writer is not None and writer.frames:
            writer.close()
            video = writer.path.read_bytes()
    record = record_from_episode(
        result, index=run.index, seed=run.seed_index, suite=config.routes, agent=config.agent
    )
    return {
        "record": record.to_json(),
        "video": video,
        "sensors": getattr(agent, "sensors", None),
    }


def _video_path(out: Path, record: RouteRecord) -> Path:
    """Where the video of a route run goes: ``out/videos/<route>_seed<k>.mp4``."""
    from pcsg_bench.core.file_names import safe_id_file_name

    # Route ids may come from a user's suite file: a safe name (built-in ids are unchanged).
    return out / "videos" / f"{safe_id_file_name(record.route_id)}_seed{record.seed}.mp4"


# --------------------------------------------------------------------------------- main
@dataclass(frozen=True)
class _Resumed:
    """What a resumed ``results.json`` brings: its records by run index of the new plan, and
    the sensor presets its runs used (a resume may have nothing left to run)."""

    records: dict[int, RouteRecord] = field(default_factory=dict)
    sensors: tuple[str, ...] = ()


def _resumed_records(path: Path, runs: list[Run], resume: bool, plan: dict[str, Any]) -> _Resumed:
    """The records of ``path`` by run index of ``runs`` (none without a file), re-indexed.

    Raises:
        FileExistsError: ``path`` exists and ``resume`` is False.
        ValueError: ``path`` holds results of another benchmark version or plan (see the module
            notes), records outside ``runs``, or does not load.
    """
    from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
    from pcsg_bench.core.resume_note import note_nothing_to_resume
    from pcsg_bench.leaderboard.results import load_results, records_from_results

    records: dict[int, RouteRecord] = {}
    if not path.exists():
        if resume:
            note_nothing_to_resume(path.parent, "evaluation", f"no {path.name}")
        return _Resumed()
    if not resume:
        raise FileExistsError(
            f"{path} exists: pass --resume to continue that evaluation, or choose --out"
        )
    doc = load_results(path)
    if doc.benchmark_version != BENCHMARK_VERSION:
        raise ValueError(
            f"{path} holds results of benchmark version {doc.benchmark_version}, but this is "
            f"benchmark version {BENCHMARK_VERSION}: they cannot be resumed into one "
            "evaluation; choose another --out (or delete the old results)"
        )
    meta = doc.data.get("meta") if isinstance(doc.data.get("meta"), dict) else {}
    if isinstance(meta.get("plan"), dict):
        diff = _plan_differences(meta["plan"], plan)
    else:  # written before meta.plan existed: what the file says of itself
        diff = [
            f"{key} (results have {meta[key]!r}, now {plan[key]!r})"
            for key in ("suite", "agent")
            if meta.get(key) and meta[key] != plan[key]
        ]
    if diff:
        raise ValueError(
            f"cannot resume {path}: the plan differs in {'; '.join(diff)}; resume with the same "
            "plan (more seeds or routes may be added), or choose another --out"
        )
    by_run = {(r.route_id, r.seed): r for r in records_from_results(doc)}
    for run in runs:
        rec = by_run.pop((run.route_id, run.seed_index), None)
        if rec is not None:
            # Extending the routes moves runs in the seed-major order: the index follows the plan.
            records[run.index] = rec if rec.index == run.index else replace(rec, index=run.index)
    if by_run:
        lost = sorted(by_run)
        raise ValueError(
            f"cannot resume {path}: {len(lost)} of its records are not in the new plan (e.g. "
            f"route {lost[0][0]!r} seed {lost[0][1]}) and would be lost; pass at least the "
            "routes and seeds already evaluated, or choose another --out"
        )
    sensors = doc.data.get("sensors")
    sensors = tuple(s for s in sensors if isinstance(s, str)) if isinstance(sensors, list) else ()
    return _Resumed(records, sensors)


def evaluate(config: EvalConfig, progress: bool = True) -> Path:
    """Run (or resume) an evaluation; returns the path of ``results.json``.

    Raises:
        FileExistsError: ``out`` holds results and ``resume`` is False.
        OutputLockedError: another evaluation is writing into ``out``.
        ValueError: ``resume`` is True but ``out`` holds results of another benchmark version
            or plan (see the module notes; choose another ``out``), or results that do not load.
    """
    from pcsg_bench.core.locks import output_lock

    plan = eval_plan(config)  # before the lock: a bad agent or checkpoint leaves no folder
    with output_lock(config.out, "evaluation") as out:
        return _evaluate_locked(config, out, plan, progress)


def _evaluate_locked(config: EvalConfig, out: Path, plan: dict[str, Any], progress: bool) -> Path:
    """The body of :func:`evaluate`, run while holding the lock of ``out``."""
    from tqdm import tqdm

    import pcsg_bench
    from pcsg_bench.core.atomic import atomic_write_bytes
    from pcsg_bench.leaderboard.labels import CheckpointRef
    from pcsg_bench.leaderboard.results import RESULTS_FILENAME, write_results

    path = out / RESULTS_FILENAME
    checkpoint = None
    if config.checkpoint is not None:
        checkpoint = CheckpointRef(config.checkpoint, plan["checkpoint"], plan["checkpoint_hash"])
    runs = plan_runs(config)
    resumed = _resumed_records(path, runs, config.resume, plan)
    records = resumed.records
    todo = [run for run in runs if run.index not in records]
    total_km = 0.0
    bar = tqdm(
        total=len(runs),
        initial=len(runs) - len(todo),
        desc="routes",
        unit="route",
        disable=not progress,
        file=sys.stderr,
    )
    sensors_used = list(resumed.sensors)  # a resumed file keeps those of its earlier runs

    def save(finished: bool) -> None:
        ordered = [records[k] for k in sorted(records)]
        write_results(
            path,
            ordered,
            suite=config.routes,
            agent=config.agent,
            env_id=ENV_ID,
            total=len(runs),
            finished=finished,
            sensors=sensors_used,
            package_version=pcsg_bench.__version__,
            plan=plan,
            label=plan["label"],
            checkpoint=checkpoint,
        )

    token = uuid.uuid4().hex  # this evaluation, for the workers' caches
    # Only a Ray node may read another copy of the checkpoint than the one the plan hashed.
    remote_hash = plan["checkpoint_hash"] if config.backend == "ray" else None
    runner = TaskRunner(config.parallel(), _worker_init, (config, token, remote_hash))
    try:
        with runner:
            for item in runner.map_unordered(_run_one, todo):
                rec = RouteRecord.from_json(item["record"])
                if item["video"] is not None:
                    atomic_write_bytes(_video_path(out, rec), item["video"])
                if item["sensors"] and item["sensors"] not in sensors_used:
                    sensors_used.append(item["sensors"])
                records[rec.index] = rec
                total_km += rec.route_completion_m / 1000.0
                bar.update(1)
                bar.set_postfix(km=f"{total_km:.2f}")
                save(finished=False)
    finally:
        bar.close()
    save(finished=True)
    return path
