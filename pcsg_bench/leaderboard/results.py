"""Route records and the CARLA-leaderboard-1.0 ``results.json`` document.

One :class:`RouteRecord` per route × evaluation seed. Its JSON form is an LB1.0
``_checkpoint.records[]`` entry (``index``, ``route_id``, ``status``, ``infractions`` with the nine
LB1.0 keys holding LB1.0-formatted messages, ``scores``, ``meta``) plus pcsg-bench fields that
LB1.0 parsers ignore (``seed``, ``suite``, ``agent``, ``route_completion_m``,
``outside_route_lanes_pct``, ``events``, ``error``).

The document written by :func:`write_results` has the LB1.0 top level (``_checkpoint`` with
``global_record``, ``progress``, ``records``; ``entry_status``, ``eligible``, ``sensors``,
``values``, ``labels``) so existing leaderboard tooling (e.g. TransFuser's
``tools/result_parser.py``) reads it, plus ``per_seed``, ``aggregated`` and ``meta`` blocks.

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

Scores are never taken on trust: every :class:`RouteRecord` (built, or parsed from a file)
recomputes its penalty from its infraction lists with LB1.0's multiplicative rule
(:func:`~pcsg_bench.leaderboard.metrics.infraction_penalty`, the off-road factor from
``outside_route_lanes_pct``, i.e. the off-road message's percentage for a plain LB1.0 record)
and its DS as ``max(RC × P, 0)``, and raises :class:`InconsistentScoresError` (a ValueError
naming the record, its route and seed, the stored and the expected value) on a mismatch, on a
``Completed`` status with RC ≠ 100, or on an off-road percentage its message contradicts. An
edited ``score_penalty`` therefore fails :func:`load_results` instead of changing the ranking.

``meta.benchmark_version`` records the :data:`~pcsg_bench.core.benchmark_version.BENCHMARK_VERSION`
that produced the file (1 when absent, :attr:`ResultsDocument.benchmark_version`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pcsg_bench.core.atomic import write_json_atomic
from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION, LEGACY_BENCHMARK_VERSION
from pcsg_bench.core.events import (
    INFRACTION_KEYS,
    STATUS_AGENT_CRASHED,
    STATUS_BLOCKED,
    STATUS_CATEGORY,
    STATUS_COMPLETED,
    STATUS_DEVIATED,
    STATUS_FAILED,
    STATUS_TIMED_OUT,
    Event,
    outside_lanes_message,
    parse_outside_lanes_message,
)
from pcsg_bench.core.json_checks import check_finite, check_int, check_mapping, check_str
from pcsg_bench.leaderboard.metrics import (
    METRICS_VERSION,
    RouteOutcome,
    aggregate_seeds,
    global_metrics,
    infraction_penalty,
    metrics_by_seed,
    route_scores,
)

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

SCORE_REL_TOL = 1e-6
"""Relative tolerance of the recomputed penalty and DS (files hold full-precision floats)."""
SCORE_ABS_TOL = 1e-9
"""Absolute tolerance of the recomputed penalty and DS."""
OFFROAD_PCT_ROUNDING = 0.005
"""Largest rounding error of the percentage in an LB1.0 off-road message (``round(pct, 2)``)."""


# --------------------------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------------------------
def _close(value: float, expected: float) -> bool:
    return abs(value - expected) <= SCORE_ABS_TOL + SCORE_REL_TOL * abs(expected)


def _record_label(index: int, route_id: str, seed: int) -> str:
    return f"record {index} (route {route_id!r}, seed {seed})"


class InconsistentScoresError(ValueError):
    """A record's stored scores contradict what its infractions and RC give (LB1.0's rule).

    Raised by :class:`Scores` (DS ≠ RC × P) and :class:`RouteRecord` (P or DS ≠ the values
    recomputed from the infraction lists, ``Completed`` with RC ≠ 100, an off-road percentage
    without or against its message). The message is one line naming the record and both values.
    """


@dataclass(frozen=True)
class Scores:
    """LB1.0 ``scores`` of one route: RC [%], penalty P, DS = max(RC × P, 0) [%].

    Raises:
        ValueError: on a value out of range; :class:`InconsistentScoresError` when DS is not
            ``max(RC × P, 0)``.
    """

    score_route: float
    score_penalty: float
    score_composed: float

    def __post_init__(self) -> None:
        rc = check_finite("scores.score_route", self.score_route)
        p = check_finite("scores.score_penalty", self.score_penalty)
        ds = check_finite("scores.score_composed", self.score_composed)
        if not 0.0 <= rc <= 100.0:
            raise ValueError(f"scores.score_route must be in [0, 100], got {rc!r}")
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"scores.score_penalty must be in [0, 1], got {p!r}")
        if abs(ds - max(rc * p, 0.0)) > 1e-6 * max(1.0, abs(ds)):
            raise InconsistentScoresError(
                f"score_composed {ds!r} does not match max(score_route × score_penalty, 0) "
                f"(expected {max(rc * p, 0.0):.10g})"
            )
        object.__setattr__(self, "score_route", rc)
        object.__setattr__(self, "score_penalty", p)
        object.__setattr__(self, "score_composed", ds)

    def to_json(self) -> dict[str, float]:
        """LB1.0 ``scores`` object."""
        return {
            "score_route": self.score_route,
            "score_penalty": self.score_penalty,
            "score_composed": self.score_composed,
        }


@dataclass(frozen=True)
class RouteMeta:
    """LB1.0 ``meta`` of one route.

    Attributes:
        route_length: dense route length L [m] (the length used for driven km).
        duration_game: simulated duration of the route [s].
        duration_system: wall-clock duration of the route [s].
    """

    route_length: float
    duration_game: float
    duration_system: float

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "route_length", check_finite("meta.route_length", self.route_length, minimum=0.0)
        )
        # LB1.0 writes -1 for durations it could not measure, so only finiteness is required.
        object.__setattr__(
            self, "duration_game", check_finite("meta.duration_game", self.duration_game)
        )
        object.__setattr__(
            self, "duration_system", check_finite("meta.duration_system", self.duration_system)
        )

    def to_json(self) -> dict[str, float]:
        """LB1.0 ``meta`` object."""
        return {
            "route_length": self.route_length,
            "duration_game": self.duration_game,
            "duration_system": self.duration_system,
        }


@dataclass(frozen=True)
class RouteRecord:
    """One route × seed result: an LB1.0 ``_checkpoint.records[]`` entry plus pcsg-bench fields.

    Construction validates every field and recomputes the scores from the infraction lists and
    RC with LB1.0's rule (see :meth:`_check_scores`), so a record with edited scores cannot exist.

    Attributes:
        index: position of the run in the evaluation (unique within a results file).
        route_id: route identifier within the suite.
        status: LB1.0 status string (see :data:`~pcsg_bench.leaderboard.metrics.STATUS_CATEGORY`).
        infractions: the nine LB1.0 keys → lists of LB1.0 messages (off-road: one summary).
        scores: LB1.0 scores.
        meta: LB1.0 meta (route_length = dense length [m], durations [s]).
        seed: evaluation seed.
        suite: route suite name.
        agent: agent name.
        route_completion_m: progress along the route [m].
        outside_route_lanes_pct: percentage of the driven distance outside the route lanes [%].
        events: timestamped events, in time order.
        error: the agent's exception text when it raised, else None.
    """

    index: int
    route_id: str
    status: str
    infractions: Mapping[str, Sequence[str]]
    scores: Scores
    meta: RouteMeta
    seed: int = 0
    suite: str = ""
    agent: str = ""
    route_completion_m: float = 0.0
    outside_route_lanes_pct: float = 0.0
    events: Sequence[Event] = field(default_factory=tuple)
    error: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", check_int("index", self.index))
        check_str("route_id", self.route_id)
        if self.status not in STATUS_CATEGORY:
            raise ValueError(
                f"status must be an LB1.0 status {sorted(STATUS_CATEGORY)}, got {self.status!r}"
            )
        infractions = check_mapping("infractions", self.infractions)
        if set(infractions) != set(INFRACTION_KEYS):
            missing = sorted(set(INFRACTION_KEYS) - set(infractions))
            extra = sorted(set(infractions) - set(INFRACTION_KEYS))
            raise ValueError(f"infractions keys: missing {missing}, unknown {extra}")
        clean: dict[str, tuple[str, ...]] = {}
        for key in INFRACTION_KEYS:
            messages = infractions[key]
            if isinstance(messages, str) or not isinstance(messages, Sequence):
                raise ValueError(f"infractions[{key!r}] must be a list of strings")
            clean[key] = tuple(check_str(f"infractions[{key!r}] item", m) for m in messages)
        object.__setattr__(self, "infractions", clean)
        if not isinstance(self.scores, Scores):
            raise ValueError(f"scores must be a Scores, got {self.scores!r}")
        if not isinstance(self.meta, RouteMeta):
            raise ValueError(f"meta must be a RouteMeta, got {self.meta!r}")
        object.__setattr__(self, "seed", check_int("seed", self.seed))
        check_str("suite", self.suite)
        check_str("agent", self.agent)
        object.__setattr__(
            self,
            "route_completion_m",
            check_finite("route_completion_m", self.route_completion_m, minimum=0.0),
        )
        pct = check_finite("outside_route_lanes_pct", self.outside_route_lanes_pct, minimum=0.0)
        if pct > 100.0:
            raise ValueError(f"outside_route_lanes_pct must be <= 100, got {pct!r}")
        object.__setattr__(self, "outside_route_lanes_pct", pct)
        events = tuple(self.events)
        for e in events:
            if not isinstance(e, Event):
                raise ValueError(f"events must hold Event objects, got {e!r}")
        object.__setattr__(self, "events", events)
        if self.error is not None:
            check_str("error", self.error)
        self._check_scores()

    def _check_scores(self) -> None:
        """Recompute P and DS from the infraction lists and RC (LB1.0's rule); raise on a mismatch.

        The off-road factor uses ``outside_route_lanes_pct``, which must agree with the off-road
        message (LB1.0 writes ``round(pct, 2)`` there). When the record knows the percentage only
        to the message's precision (always so for a plain LB1.0 record: LB1.0 scores with the
        exact percentage but writes only the rounded one), any penalty within that rounding is
        accepted.

        Raises:
            InconsistentScoresError: naming the record, the stored and the expected value.
            ValueError: on an off-road message that is not in the LB1.0 format.
        """
        label = _record_label(self.index, self.route_id, self.seed)
        rc, p, ds = self.scores.score_route, self.scores.score_penalty, self.scores.score_composed
        if self.status == STATUS_COMPLETED and rc != 100.0:
            raise InconsistentScoresError(
                f"{label}: status {STATUS_COMPLETED!r} needs score_route 100, got {rc!r}"
            )
        offroad = self.infractions["outside_route_lanes"]
        pct = self.outside_route_lanes_pct
        message_pct = math.fsum(parse_outside_lanes_message(msg)[1] for msg in offroad)
        rounding = OFFROAD_PCT_ROUNDING * len(offroad)
        if not offroad and pct > 0.0:
            raise InconsistentScoresError(
                f"{label}: outside_route_lanes_pct {pct!r} but no outside_route_lanes message"
            )
        if offroad and abs(pct - message_pct) > rounding + SCORE_ABS_TOL:
            raise InconsistentScoresError(
                f"{label}: outside_route_lanes_pct {pct!r} does not match its off-road message "
                f"({message_pct!r}%)"
            )
        counts = self.infraction_counts
        if offroad and pct == message_pct:
            # Only the message's rounded percentage is known: P may lie anywhere in its range.
            low = infraction_penalty(counts, min(100.0, pct + rounding))
            high = infraction_penalty(counts, max(0.0, pct - rounding))
            expected_p = min(max(p, low), high)
            middle = infraction_penalty(counts, pct)
            spread = max(high - middle, middle - low)
            expected_text = f"{middle:.10g} ± {spread:.2g}, its off-road % being rounded"
        else:
            expected_p = infraction_penalty(counts, pct)
            expected_text = f"{expected_p:.10g}"
        if not _close(p, expected_p):
            raise InconsistentScoresError(
                f"{label}: score_penalty {p!r} does not match its infractions "
                f"(expected {expected_text})"
            )
        expected_ds = max(rc * expected_p, 0.0)
        if not _close(ds, expected_ds):
            raise InconsistentScoresError(
                f"{label}: score_composed {ds!r} does not match score_route × score_penalty "
                f"(expected {expected_ds:.10g})"
            )

    @property
    def infraction_counts(self) -> dict[str, int]:
        """Number of LB1.0 messages per infraction key."""
        return {k: len(v) for k, v in self.infractions.items()}

    @property
    def offroad_m(self) -> float:
        """Metres driven outside the route lanes, read from the LB1.0 off-road message.

        This is what TransFuser's parser does; it therefore works on plain LB1.0 records too.
        """
        messages = self.infractions["outside_route_lanes"]
        return sum(parse_outside_lanes_message(m)[0] for m in messages)

    def outcome(self) -> RouteOutcome:
        """The scoring view of this record (input to the :mod:`metrics` functions)."""
        return RouteOutcome(
            route_id=self.route_id,
            seed=self.seed,
            status=self.status,
            route_completion_pct=self.scores.score_route,
            score_penalty=self.scores.score_penalty,
            score_composed=self.scores.score_composed,
            route_length_m=self.meta.route_length,
            infraction_counts=self.infraction_counts,
            offroad_m=self.offroad_m,
        )

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict: the LB1.0 record fields plus the pcsg-bench fields."""
        return {
            "index": self.index,
            "route_id": self.route_id,
            "status": self.status,
            "infractions": {k: list(self.infractions[k]) for k in INFRACTION_KEYS},
            "scores": self.scores.to_json(),
            "meta": self.meta.to_json(),
            "seed": self.seed,
            "suite": self.suite,
            "agent": self.agent,
            "route_completion_m": self.route_completion_m,
            "outside_route_lanes_pct": self.outside_route_lanes_pct,
            "events": [e.to_json() for e in self.events],
            "error": self.error,
        }

    @classmethod
    def from_json(cls, data: Any) -> RouteRecord:
        """Parse a record; plain LB1.0 records (without pcsg-bench fields) are accepted.

        For an LB1.0 record the pcsg-bench fields default to: seed 0, suite/agent ``""``,
        ``route_completion_m = RC/100 × L``, ``outside_route_lanes_pct`` from the off-road
        message (0 without one), no events, no error. The stored scores are checked against
        the infraction lists and RC (LB1.0's rule), as for every :class:`RouteRecord`.

        Raises:
            ValueError: naming the first malformed or missing field.
            InconsistentScoresError: when the stored scores contradict the record (the message
                names the record's index, route and seed, the stored and the expected value).
        """
        data = check_mapping("record", data)
        for key in ("index", "route_id", "status", "infractions", "scores", "meta"):
            if key not in data:
                raise ValueError(f"record is missing the LB1.0 field {key!r}")
        s = check_mapping("scores", data["scores"])
        m = check_mapping("meta", data["meta"])
        for key in ("score_route", "score_penalty", "score_composed"):
            if key not in s:
                raise ValueError(f"scores is missing {key!r}")
        for key in ("route_length", "duration_game", "duration_system"):
            if key not in m:
                raise ValueError(f"meta is missing {key!r}")
        index = check_int("index", data["index"])
        route_id = check_str("route_id", data["route_id"])
        seed = check_int("seed", data.get("seed", 0))
        try:
            scores = Scores(s["score_route"], s["score_penalty"], s["score_composed"])
        except InconsistentScoresError as exc:
            raise InconsistentScoresError(f"{_record_label(index, route_id, seed)}: {exc}") from exc
        meta = RouteMeta(m["route_length"], m["duration_game"], m["duration_system"])
        infractions = check_mapping("infractions", data["infractions"])
        if "route_completion_m" in data:
            rc_m = data["route_completion_m"]
        else:
            rc_m = scores.score_route / 100.0 * meta.route_length
        if "outside_route_lanes_pct" in data:
            pct = data["outside_route_lanes_pct"]
        else:
            offroad = infractions.get("outside_route_lanes") or []
            pct = sum(parse_outside_lanes_message(msg)[1] for msg in offroad) if offroad else 0.0
        events = data.get("events") or []
        if not isinstance(events, list):
            raise ValueError("events must be a list")
        return cls(
            index=index,
            route_id=route_id,
            status=data["status"],
            infractions=infractions,
            scores=scores,
            meta=meta,
            seed=seed,
            suite=data.get("suite", ""),
            agent=data.get("agent", ""),
            route_completion_m=rc_m,
            outside_route_lanes_pct=pct,
            events=tuple(Event.from_json(e) for e in events),
            error=data.get("error"),
        )


def route_status(completed: bool, event_types: Sequence[str], error: str | None) -> str:
    """LB1.0 status of a route from how it ended.

    LB1.0's precedence is reproduced: a completed route is ``Completed``; otherwise the failure
    reason starts as the agent crash and is overwritten by a timeout, then a route deviation,
    then a block (the order in which LB1.0 evaluates its criteria); no reason gives ``Failed``.
    """
    if completed:
        return STATUS_COMPLETED
    status = STATUS_FAILED
    if error is not None:
        status = STATUS_AGENT_CRASHED
    if "route_timeout" in event_types:
        status = STATUS_TIMED_OUT
    if "route_dev" in event_types:
        status = STATUS_DEVIATED
    if "vehicle_blocked" in event_types:
        status = STATUS_BLOCKED
    return status


def make_route_record(
    *,
    index: int,
    route_id: str,
    seed: int,
    suite: str,
    agent: str,
    route_length_m: float,
    route_completion_pct: float,
    route_completion_m: float,
    completed: bool,
    outside_route_lanes_pct: float,
    outside_route_lanes_m: float,
    events: Sequence[Event],
    duration_game: float,
    duration_system: float,
    error: str | None = None,
) -> RouteRecord:
    """Build a scored :class:`RouteRecord` from what the environment measured.

    The infraction lists hold each event's message (off-road events excepted); the off-road list
    holds one LB1.0 summary message when ``outside_route_lanes_m > 0``. Scores come from
    :func:`~pcsg_bench.leaderboard.metrics.route_scores`, the status from :func:`route_status`
    (an agent exception ⇒ ``Failed - Agent crashed``, the text kept in ``error``).

    Args:
        index: position of this run in the evaluation (unique per results file).
        route_id: route identifier.
        seed: evaluation seed.
        suite: route suite name.
        agent: agent name.
        route_length_m: dense route length L [m].
        route_completion_pct: RC measured by the env [%] (forced to 100 when ``completed``).
        route_completion_m: progress along the route [m].
        completed: the env's success verdict (RC > 99 % and within 10 m of the goal).
        outside_route_lanes_pct: off-road share of the driven distance [%].
        outside_route_lanes_m: off-road distance [m]; > 0 exactly when the pct is > 0.
        events: the route's events (sorted by time here).
        duration_game: simulated duration [s].
        duration_system: wall-clock duration [s].
        error: the agent's exception text if it raised, else None.

    Raises:
        ValueError: on inconsistent or out-of-range inputs.
    """
    events = sorted(events, key=lambda e: e.time)
    for e in events:
        if not isinstance(e, Event):
            raise ValueError(f"events must hold Event objects, got {e!r}")
    offroad_m = check_finite("outside_route_lanes_m", outside_route_lanes_m, minimum=0.0)
    offroad_pct = check_finite("outside_route_lanes_pct", outside_route_lanes_pct, minimum=0.0)
    if (offroad_m > 0.0) != (offroad_pct > 0.0):
        raise ValueError(
            "outside_route_lanes_m and outside_route_lanes_pct must both be zero or both positive, "
            f"got {offroad_m!r} m and {offroad_pct!r} %"
        )
    infractions: dict[str, list[str]] = {k: [] for k in INFRACTION_KEYS}
    for e in events:
        if e.type != "outside_route_lanes":
            infractions[e.type].append(e.message)
    if offroad_m > 0.0:
        infractions["outside_route_lanes"].append(outside_lanes_message(offroad_m, offroad_pct))
    counts = {k: len(v) for k, v in infractions.items()}
    scores = route_scores(route_completion_pct, counts, offroad_pct, completed)
    return RouteRecord(
        index=index,
        route_id=route_id,
        status=route_status(completed, [e.type for e in events], error),
        infractions=infractions,
        scores=Scores(**scores),
        meta=RouteMeta(route_length_m, duration_game, duration_system),
        seed=seed,
        suite=suite,
        agent=agent,
        route_completion_m=route_completion_m,
        outside_route_lanes_pct=offroad_pct,
        events=tuple(events),
        error=error,
    )


# --------------------------------------------------------------------------------------------
# The results.json document
# --------------------------------------------------------------------------------------------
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
) -> dict[str, Any]:
    """The results.json document as a dict (pure; :func:`write_results` writes it).

    ``meta`` records the suite, agent, env id, package version, ``metrics_version`` and
    ``benchmark_version`` (:data:`~pcsg_bench.core.benchmark_version.BENCHMARK_VERSION`).

    Args:
        records: the route × seed records so far.
        suite: route suite name; every record must carry it.
        agent: agent name; every record must carry it.
        env_id: Gymnasium env id the records were produced with.
        total: number of route × seed runs planned (``progress[1]``); default ``len(records)``.
        finished: False while the evaluation is still running (``entry_status`` "Started").
        sensors: LB1.0 sensor icon names (e.g. ``carla_camera``, ``carla_lidar``).
        package_version: pcsg-bench version; default the installed one.

    Raises:
        ValueError: on records of another suite/agent, duplicate runs, or ``total`` too small.
    """
    check_str("suite", suite)
    check_str("agent", agent)
    check_str("env_id", env_id)
    ordered = _check_records(records, suite, agent)
    total = len(ordered) if total is None else check_int("total", total)
    if total < len(ordered):
        raise ValueError(f"total ({total}) is smaller than the number of records ({len(ordered)})")
    if package_version is None:
        import pcsg_bench

        package_version = pcsg_bench.__version__

    if not finished:
        entry_status, eligible = ENTRY_STARTED, False
    elif len(ordered) != total:
        entry_status, eligible = ENTRY_MISSING_DATA, False
    elif any("Agent" in r.status for r in ordered):
        entry_status, eligible = ENTRY_AGENT_ERRORS, True
    else:
        entry_status, eligible = ENTRY_FINISHED, True

    if ordered:
        global_record = _global_record(ordered)
        s, inf = global_record["scores"], global_record["infractions"]
        values = [f"{v:.3f}" for v in (s["score_composed"], s["score_route"], s["score_penalty"])]
        values += [f"{inf[k]:.3f}" for k in INFRACTION_KEYS]
        labels = list(LB_LABELS)
        per_seed = metrics_by_seed(r.outcome() for r in ordered)
        per_seed_json = {str(seed): g.to_json() for seed, g in per_seed.items()}
        aggregated = {k: v.to_json() for k, v in aggregate_seeds(per_seed).items()}
    else:
        global_record, values, labels, per_seed_json, aggregated = {}, [], [], {}, {}

    return {
        "_checkpoint": {
            "global_record": global_record,
            "progress": [len(ordered), total],
            "records": [r.to_json() for r in ordered],
        },
        "entry_status": entry_status,
        "eligible": eligible,
        "sensors": [check_str("sensor", x) for x in sensors],
        "values": values,
        "labels": labels,
        "per_seed": per_seed_json,
        "aggregated": aggregated,
        "meta": {
            "suite": suite,
            "agent": agent,
            "env_id": env_id,
            "package_version": package_version,
            "metrics_version": METRICS_VERSION,
            "benchmark_version": BENCHMARK_VERSION,
            "seeds": sorted({r.seed for r in ordered}),
            "route_length": "dense route length [m]",
            "infractions_per_km": "pooled: sum(count) / sum(RC/100 * route_length / 1000)",
        },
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
    except json.JSONDecodeError as exc:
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
    )
