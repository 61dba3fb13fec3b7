"""The CARLA-leaderboard-1.0 ``results.json`` document: build, write, load.

The document written by :func:`write_results` has the LB1.0 top level (``_checkpoint`` with
``global_record``, ``progress``, ``records``; ``entry_status``, ``eligible``, ``sensors``,
``values``, ``labels``) so existing leaderboard tooling (e.g. TransFuser's
``tools/result_parser.py``) reads it, plus ``per_seed``, ``aggregated`` and ``meta`` blocks, and
``scores_lb2`` (leaderboard 2.0's scores of the same runs, :mod:`.metrics_lb2`: ``per_seed`` and
``aggregated`` like LB1.0's) when every record has them.
Its records are :class:`~pcsg_bench.leaderboard.records.RouteRecord` objects (re-exported here
with the rest of :mod:`pcsg_bench.leaderboard.records`).

Compatibility notes (what LB1.0 does, reproduced on purpose):
    * ``values`` are strings with 3 decimals; ``labels`` are LB1.0's names.
    * ``global_record.scores_std_dev`` is the N−1 std over records, the string ``"NaN"`` for one.
    * ``entry_status`` follows LB1.0's rule: ``"Finished with missing data"`` (not eligible) when
      routes are missing, else ``"Finished with agent errors"`` as soon as any route status
      contains ``"Agent"`` (that includes deviations, blocks and timeouts), else ``"Finished"``.
Where pcsg-bench differs (documented in :mod:`pcsg_bench.leaderboard.metrics`):
    * ``global_record.infractions`` are *pooled* per-km rates over driven km (RC/100 × L), not
      LB1.0's sum of per-route rates.
    * Messages carry pcsg-bench world coordinates (x east, y north, z = 0), not CARLA's.

Every record's scores are recomputed on load (see :mod:`pcsg_bench.leaderboard.records`), so an
edited ``score_penalty`` fails :func:`load_results` instead of changing the ranking.

``meta.benchmark_version`` records the :data:`~pcsg_bench.core.benchmark_version.BENCHMARK_VERSION`
that produced the file (1 when absent, :attr:`ResultsDocument.benchmark_version`);
``meta.label`` the run's leaderboard label and ``meta.checkpoint`` the checkpoint it drove with
(:mod:`pcsg_bench.leaderboard.labels`; older files get the default label when loaded).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION, LEGACY_BENCHMARK_VERSION
from pcsg_bench.core.events import INFRACTION_KEYS, STATUS_COMPLETED, STATUS_FAILED
from pcsg_bench.core.json_checks import check_int, check_mapping, check_str
from pcsg_bench.leaderboard.labels import CheckpointRef, check_label, default_label
from pcsg_bench.leaderboard.metrics import (
    METRICS_VERSION,
    aggregate_seeds,
    global_metrics,
    metrics_by_seed,
)
from pcsg_bench.leaderboard.metrics_lb2 import (
    LB2_METRICS_VERSION,
    aggregate_lb2_seeds,
    lb2_metrics_by_seed,
)

# Re-exported: the records lived in this module before it was split (importers use either path).
from pcsg_bench.leaderboard.records import (
    OFFROAD_PCT_ROUNDING,
    SCORE_ABS_TOL,
    SCORE_REL_TOL,
    InconsistentScoresError,
    RouteMeta,
    RouteRecord,
    Scores,
    make_route_record,
    route_status,
)

__all__ = [
    "ENTRY_AGENT_ERRORS",
    "ENTRY_FINISHED",
    "ENTRY_MISSING_DATA",
    "ENTRY_STARTED",
    "LB_LABELS",
    "OFFROAD_PCT_ROUNDING",
    "RESULTS_FILENAME",
    "SCORE_ABS_TOL",
    "SCORE_REL_TOL",
    "InconsistentScoresError",
    "ResultsDocument",
    "RouteMeta",
    "RouteRecord",
    "Scores",
    "build_results",
    "load_results",
    "make_route_record",
    "records_from_results",
    "resolve_results_path",
    "route_status",
    "write_results",
]

RESULTS_FILENAME = "results.json"

LB_LABELS: tuple[str, ...] = (
    "Avg. driving score",
    "Avg. route completion",
    "Avg. infraction penalty",
    "Collisions with pedestrians",
    "Collisions with vehicles",
    "Collisions with layout",
    "Red lights infractions",
    "Stop sign infractions",
    "Off-road infractions",
    "Route deviations",
    "Route timeouts",
    "Agent blocked",
)
"""LB1.0 ``labels``: DS, RC, IS, then the per-km infractions in :data:`INFRACTION_KEYS` order."""

ENTRY_STARTED = "Started"
ENTRY_FINISHED = "Finished"
ENTRY_MISSING_DATA = "Finished with missing data"
ENTRY_AGENT_ERRORS = "Finished with agent errors"


def _check_records(records: Sequence[RouteRecord], suite: str, agent: str) -> list[RouteRecord]:
    seen_index: set[int] = set()
    seen_run: set[tuple[str, int]] = set()
    for r in records:
        if not isinstance(r, RouteRecord):
            raise ValueError(f"records must be RouteRecord objects, got {type(r).__name__}")
        if r.suite != suite or r.agent != agent:
            raise ValueError(
                f"record {r.index} ({r.route_id!r}) is for suite {r.suite!r} / agent {r.agent!r}, "
                f"but the results are for suite {suite!r} / agent {agent!r}"
            )
        if r.index in seen_index:
            raise ValueError(f"duplicate record index {r.index}")
        if (r.route_id, r.seed) in seen_run:
            raise ValueError(f"duplicate record for route {r.route_id!r} seed {r.seed}")
        seen_index.add(r.index)
        seen_run.add((r.route_id, r.seed))
    return sorted(records, key=lambda r: r.index)


def _global_record(records: Sequence[RouteRecord]) -> dict[str, Any]:
    g = global_metrics([r.outcome() for r in records])
    exceptions = [[r.route_id, r.index, r.status] for r in records if r.status != STATUS_COMPLETED]
    if g.n_routes > 1:
        std: dict[str, Any] = {
            "score_route": g.route_completion.std,
            "score_penalty": g.infraction_score.std,
            "score_composed": g.driving_score.std,
        }
    else:
        std = dict.fromkeys(("score_route", "score_penalty", "score_composed"), "NaN")
    return {
        "index": -1,
        "route_id": -1,
        "status": STATUS_COMPLETED if not exceptions else STATUS_FAILED,
        "infractions": dict(g.per_km),
        "scores": {
            "score_route": g.route_completion.mean,
            "score_penalty": g.infraction_score.mean,
            "score_composed": g.driving_score.mean,
        },
        "scores_std_dev": std,
        "meta": {"exceptions": exceptions} if exceptions else {},
    }


class _Summary(NamedTuple):
    """The blocks of a results document computed from its records (all empty for none)."""

    global_record: dict[str, Any]
    values: list[str]
    labels: list[str]
    per_seed: dict[str, Any]
    aggregated: dict[str, Any]
    scores_lb2: dict[str, Any] | None


def _lb2_summary(ordered: Sequence[RouteRecord]) -> dict[str, Any] | None:
    """``scores_lb2``: LB2.0's per-seed and aggregated scores; None unless every record has them."""
    outcomes = [r.lb2_outcome() for r in ordered]
    if not outcomes or any(o is None for o in outcomes):
        return None
    per_seed = lb2_metrics_by_seed(o for o in outcomes if o is not None)
    return {
        "per_seed": {str(seed): g.to_json() for seed, g in per_seed.items()},
        "aggregated": {k: v.to_json() for k, v in aggregate_lb2_seeds(per_seed).items()},
    }


def _summary(ordered: Sequence[RouteRecord]) -> _Summary:
    if not ordered:
        return _Summary({}, [], [], {}, {}, None)
    global_record = _global_record(ordered)
    s, inf = global_record["scores"], global_record["infractions"]
    values = [f"{v:.3f}" for v in (s["score_composed"], s["score_route"], s["score_penalty"])]
    values += [f"{inf[k]:.3f}" for k in INFRACTION_KEYS]
    per_seed = metrics_by_seed(r.outcome() for r in ordered)
    return _Summary(
        global_record=global_record,
        values=values,
        labels=list(LB_LABELS),
        per_seed={str(seed): g.to_json() for seed, g in per_seed.items()},
        aggregated={k: v.to_json() for k, v in aggregate_seeds(per_seed).items()},
        scores_lb2=_lb2_summary(ordered),
    )


def _entry_status(ordered: Sequence[RouteRecord], total: int, finished: bool) -> tuple[str, bool]:
    """LB1.0 ``entry_status`` and ``eligible`` (the rule in the module notes)."""
    if not finished:
        return ENTRY_STARTED, False
    if len(ordered) != total:
        return ENTRY_MISSING_DATA, False
    if any("Agent" in r.status for r in ordered):
        return ENTRY_AGENT_ERRORS, True
    return ENTRY_FINISHED, True


def _meta(
    suite: str,
    agent: str,
    env_id: str,
    package_version: str | None,
    ordered: Sequence[RouteRecord],
    label: str,
    checkpoint: CheckpointRef | None,
) -> dict[str, Any]:
    """The ``meta`` block without the plan (:func:`build_results` documents the fields)."""
    if package_version is None:
        import pcsg_bench

        package_version = pcsg_bench.__version__
    return {
        "suite": suite,
        "agent": agent,
        "label": label,
        "checkpoint": None if checkpoint is None else checkpoint.to_json(),
        "env_id": env_id,
        "package_version": package_version,
        "metrics_version": METRICS_VERSION,
        "metrics_version_lb2": LB2_METRICS_VERSION,
        "benchmark_version": BENCHMARK_VERSION,
        "seeds": sorted({r.seed for r in ordered}),
        "route_length": "dense route length [m]",
        "infractions_per_km": "pooled: sum(count) / sum(RC/100 * route_length / 1000)",
    }


def build_results(
    records: Sequence[RouteRecord],
    *,
    suite: str,
    agent: str,
    env_id: str,
    total: int | None = None,
    finished: bool = True,
    sensors: Sequence[str] = (),
    package_version: str | None = None,
    plan: Mapping[str, Any] | None = None,
    label: str | None = None,
    checkpoint: CheckpointRef | None = None,
) -> dict[str, Any]:
    """The results.json document as a dict (pure; :func:`write_results` writes it).

    ``meta`` records the suite, agent, env id, package version, ``metrics_version`` and
    ``benchmark_version`` (:data:`~pcsg_bench.core.benchmark_version.BENCHMARK_VERSION`), the
    run's ``label`` (:mod:`~pcsg_bench.leaderboard.labels`; default: the agent name, plus the
    checkpoint's name), ``checkpoint`` (:class:`~pcsg_bench.leaderboard.labels.CheckpointRef`
    or ``None``) and ``plan`` when given (the evaluator's full plan, checked when an evaluation
    is resumed).

    Args:
        records: the route × seed records so far.
        suite: route suite name; every record must carry it.
        agent: agent name; every record must carry it.
        env_id: Gymnasium env id the records were produced with.
        total: number of route × seed runs planned (``progress[1]``); default ``len(records)``.
        finished: False while the evaluation is still running (``entry_status`` "Started").
        sensors: LB1.0 sensor icon names (e.g. ``carla_camera``, ``carla_lidar``).
        package_version: pcsg-bench version; default the installed one.
        plan: the evaluation's plan (``meta.plan``; JSON values), or ``None`` for no plan.
        label: the leaderboard label; ``None`` = :func:`~pcsg_bench.leaderboard.labels.default_label`
            of ``agent`` and ``checkpoint``.
        checkpoint: the checkpoint the agent drove with, if any.

    Raises:
        ValueError: on records of another suite/agent, duplicate runs, ``total`` too small, or
            a bad label.
    """
    check_str("suite", suite)
    check_str("agent", agent)
    check_str("env_id", env_id)
    ordered = _check_records(records, suite, agent)
    total = len(ordered) if total is None else check_int("total", total)
    if total < len(ordered):
        raise ValueError(f"total ({total}) is smaller than the number of records ({len(ordered)})")
    entry_status, eligible = _entry_status(ordered, total, finished)
    summary = _summary(ordered)
    if label is None:
        label = default_label(agent, None if checkpoint is None else checkpoint.resolved)
    meta = _meta(suite, agent, env_id, package_version, ordered, check_label(label), checkpoint)
    if plan is not None:
        meta["plan"] = dict(check_mapping("plan", plan))
    lb2 = {} if summary.scores_lb2 is None else {"scores_lb2": summary.scores_lb2}
    return {
        "_checkpoint": {
            "global_record": summary.global_record,
            "progress": [len(ordered), total],
            "records": [r.to_json() for r in ordered],
        },
        "entry_status": entry_status,
        "eligible": eligible,
        "sensors": [check_str("sensor", x) for x in sensors],
        "values": summary.values,
        "labels": summary.labels,
        "per_seed": summary.per_seed,
        "aggregated": summary.aggregated,
        **lb2,
        "meta": meta,
    }


def write_results(
    path: str | os.PathLike[str],
    records: Sequence[RouteRecord],
    *,
    suite: str,
    agent: str,
    env_id: str,
    total: int | None = None,
    finished: bool = True,
    sensors: Sequence[str] = (),
    package_version: str | None = None,
    plan: Mapping[str, Any] | None = None,
    label: str | None = None,
    checkpoint: CheckpointRef | None = None,
) -> Path:
    """Build the results document (:func:`build_results`) and write it atomically to ``path``.

    Call it after every route with ``finished=False`` to checkpoint a long evaluation (resume with
    :func:`load_results` + :func:`records_from_results`), and once more with ``finished=True``.

    Returns:
        The path written.
    """
    doc = build_results(
        records,
        suite=suite,
        agent=agent,
        env_id=env_id,
        total=total,
        finished=finished,
        sensors=sensors,
        package_version=package_version,
        plan=plan,
        label=label,
        checkpoint=checkpoint,
    )
    return write_json_atomic(path, doc)


@dataclass(frozen=True)
class ResultsDocument:
    """A loaded results.json.

    Attributes:
        path: the file read.
        records: the parsed route records, in file order.
        suite: from ``meta.suite``, else the records' common suite, else ``""``.
        agent: from ``meta.agent``, else the records' common agent, else the folder name.
        env_id: from ``meta.env_id`` (``""`` for a plain LB1.0 file).
        entry_status: LB1.0 ``entry_status``.
        eligible: LB1.0 ``eligible``.
        progress: LB1.0 ``_checkpoint.progress`` as (done, total).
        data: the raw JSON document.
        benchmark_version: from ``meta.benchmark_version``; 1 when absent (files written before
            the field existed, plain LB1.0 files).
        label: the leaderboard label, from ``meta.label``; for files written before labels
            existed the agent, plus the checkpoint's name when the file records one; ``""`` (in
            a document built by hand) means ``agent``.
        checkpoint: from ``meta.checkpoint``, else what ``meta.plan`` records of it (older
            files), else ``None``.
    """

    path: Path
    records: tuple[RouteRecord, ...]
    suite: str
    agent: str
    env_id: str
    entry_status: str
    eligible: bool
    progress: tuple[int, int]
    data: Mapping[str, Any]
    benchmark_version: int = LEGACY_BENCHMARK_VERSION
    label: str = ""
    checkpoint: CheckpointRef | None = None

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.agent)


def resolve_results_path(path: str | os.PathLike[str]) -> Path:
    """``path`` itself for a file, ``path/results.json`` for a folder.

    Raises:
        FileNotFoundError: naming the missing path.
    """
    p = Path(path)
    if p.is_dir():
        p = p / RESULTS_FILENAME
    if not p.is_file():
        raise FileNotFoundError(f"results file not found: {p}")
    return p


def _common(values: Sequence[str]) -> str:
    unique = {v for v in values if v}
    return unique.pop() if len(unique) == 1 else ""


def records_from_results(results: ResultsDocument | Mapping[str, Any]) -> list[RouteRecord]:
    """The route records of a loaded document or of a raw results dict (LB1.0 files too).

    Raises:
        ValueError: when ``_checkpoint.records`` is missing or a record is malformed (naming
            the record's position and route id), or :class:`InconsistentScoresError` when a
            record's stored scores contradict its infractions (naming its index, route and seed).
    """
    if isinstance(results, ResultsDocument):
        return list(results.records)
    data = check_mapping("results", results)
    checkpoint = data.get("_checkpoint")
    if not isinstance(checkpoint, Mapping) or not isinstance(checkpoint.get("records"), list):
        raise ValueError("results have no _checkpoint.records list")
    out = []
    for i, raw in enumerate(checkpoint["records"]):
        try:
            out.append(RouteRecord.from_json(raw))
        except InconsistentScoresError:
            raise  # already names the record, its route and seed
        except ValueError as exc:
            rid = raw.get("route_id") if isinstance(raw, Mapping) else None
            raise ValueError(f"record {i} (route_id {rid!r}): {exc}") from exc
    return out


def load_results(path: str | os.PathLike[str]) -> ResultsDocument:
    """Read and validate a results.json (a file, or a folder holding ``results.json``).

    Every record's scores are recomputed from its infractions (see :class:`RouteRecord`), so an
    edited score is an error here, not a different ranking.

    Raises:
        FileNotFoundError: when the file does not exist.
        ValueError: naming the file and the problem (bad JSON, missing LB1.0 fields, bad record,
            scores that do not match their infractions, a bad ``meta.benchmark_version``).
    """
    p = resolve_results_path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:  # a binary file: the decoder's message names no file
        raise ValueError(
            f"{p}: not a results file (binary, not UTF-8 JSON text: {exc.reason} at byte "
            f"{exc.start})"
        ) from exc
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"{p}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{p}: the top level must be a JSON object")
    try:
        records = records_from_results(data)
    except InconsistentScoresError as exc:
        raise InconsistentScoresError(f"{p}: {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from exc
    meta = data.get("meta") if isinstance(data.get("meta"), Mapping) else {}
    progress = data["_checkpoint"].get("progress") or [len(records), len(records)]
    if (
        not isinstance(progress, list)
        or len(progress) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in progress)
    ):
        raise ValueError(f"{p}: _checkpoint.progress must be [done, total], got {progress!r}")
    version = meta.get("benchmark_version", LEGACY_BENCHMARK_VERSION)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ValueError(f"{p}: meta.benchmark_version must be an int >= 1, got {version!r}")
    agent = meta.get("agent") or _common([r.agent for r in records])
    if not agent:
        agent = p.parent.name if p.name == RESULTS_FILENAME else p.stem
    try:
        checkpoint, label = _checkpoint_and_label(meta, agent)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from exc
    return ResultsDocument(
        path=p,
        records=tuple(records),
        suite=meta.get("suite") or _common([r.suite for r in records]),
        agent=agent,
        env_id=meta.get("env_id", ""),
        entry_status=str(data.get("entry_status", "")),
        eligible=bool(data.get("eligible", False)),
        progress=(progress[0], progress[1]),
        data=data,
        benchmark_version=version,
        label=label,
        checkpoint=checkpoint,
    )


def _checkpoint_and_label(meta: Mapping[str, Any], agent: str) -> tuple[CheckpointRef | None, str]:
    """``meta.checkpoint`` and ``meta.label``, or what an older file's meta implies for them.

    Raises:
        ValueError: a malformed ``meta.checkpoint`` or ``meta.label``.
    """
    if meta.get("checkpoint") is not None:
        checkpoint = CheckpointRef.from_json(meta["checkpoint"])
    elif isinstance(meta.get("plan"), Mapping):
        checkpoint = CheckpointRef.from_plan(meta["plan"])
    else:
        checkpoint = None
    if "label" in meta:
        return checkpoint, check_label(meta["label"])
    return checkpoint, default_label(agent, None if checkpoint is None else checkpoint.resolved)
