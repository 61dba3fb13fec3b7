"""Route records: one LB1.0 ``_checkpoint.records[]`` entry per route × evaluation seed.

A :class:`RouteRecord`'s JSON form is an LB1.0 record (``index``, ``route_id``, ``status``,
``infractions`` with the nine LB1.0 keys holding LB1.0-formatted messages, ``scores``, ``meta``)
plus pcsg-bench fields that LB1.0 parsers ignore (``seed``, ``suite``, ``agent``,
``route_completion_m``, ``outside_route_lanes_pct``, ``events``, ``error``).
:func:`make_route_record` builds one from what the environment measured; the document that holds
them is :mod:`pcsg_bench.leaderboard.results`.

Scores are never taken on trust: every :class:`RouteRecord` (built, or parsed from a file)
recomputes its penalty from its infraction lists with LB1.0's multiplicative rule
(:func:`~pcsg_bench.leaderboard.metrics.infraction_penalty`, the off-road factor from
``outside_route_lanes_pct``, i.e. the off-road message's percentage for a plain LB1.0 record)
and its DS as ``max(RC × P, 0)``, and raises :class:`InconsistentScoresError` (a ValueError
naming the record, its route and seed, the stored and the expected value) on a mismatch, on a
``Completed`` status with RC ≠ 100, or on an off-road percentage its message contradicts. An
edited ``score_penalty`` therefore fails to load instead of changing the ranking.

Leaderboard 2.0's scores ride along (``infractions_lb2`` with the
:data:`~pcsg_bench.core.events.LB2_INFRACTION_KEYS`, ``scores_lb2``; records written before they
existed have neither) and are checked the same way: ``P2 = P × ``
:func:`~pcsg_bench.leaderboard.metrics_lb2.lb2_penalty_factor`, ``DS2 = max(RC × P2, 0)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from pcsg_bench.core.events import (
    INFRACTION_KEYS,
    LB2_INFRACTION_KEYS,
    STATUS_AGENT_CRASHED,
    STATUS_BLOCKED,
    STATUS_CATEGORY,
    STATUS_COMPLETED,
    STATUS_DEVIATED,
    STATUS_FAILED,
    STATUS_TIMED_OUT,
    Event,
    RouteStatus,
    outside_lanes_message,
    parse_outside_lanes_message,
)
from pcsg_bench.core.json_checks import check_finite, check_int, check_mapping, check_str
from pcsg_bench.leaderboard.metrics import RouteOutcome, infraction_penalty, route_scores
from pcsg_bench.leaderboard.metrics_lb2 import Lb2Outcome, lb2_penalty_factor, route_efficiency

if TYPE_CHECKING:
    from pcsg_bench.rollout import EpisodeResult

SCORE_REL_TOL = 1e-6
"""Relative tolerance of the recomputed penalty and DS (files hold full-precision floats)."""
SCORE_ABS_TOL = 1e-9
"""Absolute tolerance of the recomputed penalty and DS."""
OFFROAD_PCT_ROUNDING = 0.005
"""Largest rounding error of the percentage in an LB1.0 off-road message (``round(pct, 2)``)."""


def _check_lists(
    name: str, lists: Mapping[str, Sequence[str]], keys: Sequence[str]
) -> dict[str, tuple[str, ...]]:
    """``lists`` with exactly ``keys``, each a list of strings (as tuples).

    Raises:
        ValueError: naming the missing or unknown keys, or a list that is not of strings.
    """
    lists = check_mapping(name, lists)
    if set(lists) != set(keys):
        missing = sorted(set(keys) - set(lists))
        extra = sorted(set(lists) - set(keys))
        raise ValueError(f"{name} keys: missing {missing}, unknown {extra}")
    clean: dict[str, tuple[str, ...]] = {}
    for key in keys:
        messages = lists[key]
        if isinstance(messages, str) or not isinstance(messages, Sequence):
            raise ValueError(f"{name}[{key!r}] must be a list of strings")
        clean[key] = tuple(check_str(f"{name}[{key!r}] item", m) for m in messages)
    return clean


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
        infractions_lb2: the LB2.0 keys → their LB2.0 messages, or None (a record without
            LB2.0 scores: written before they existed, or a plain LB1.0 record).
        scores_lb2: LB2.0 scores (RC as LB1.0's), present exactly with ``infractions_lb2``.
        efficiency_pct: Bench2Drive's efficiency checkpoints: the ego's mean speed in % of the
            surrounding traffic's on each twentieth of the route driven, or None (older records).
        comfort: Bench2Drive's comfort: the fraction of the route's 2 s stretches inside nuPlan's
            comfort bounds, or None (older records, or a route that ended before a step).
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
    infractions_lb2: Mapping[str, Sequence[str]] | None = None
    scores_lb2: Scores | None = None
    efficiency_pct: Sequence[float] | None = None
    comfort: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", check_int("index", self.index))
        check_str("route_id", self.route_id)
        if self.status not in STATUS_CATEGORY:
            raise ValueError(
                f"status must be an LB1.0 status {sorted(STATUS_CATEGORY)}, got {self.status!r}"
            )
        clean = _check_lists("infractions", self.infractions, INFRACTION_KEYS)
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
        self._check_lb2_scores()
        if self.efficiency_pct is not None:
            if isinstance(self.efficiency_pct, str) or not isinstance(
                self.efficiency_pct, Sequence
            ):
                raise ValueError("efficiency_pct must be a list of percentages")
            values = tuple(
                check_finite("efficiency_pct item", v, minimum=0.0) for v in self.efficiency_pct
            )
            object.__setattr__(self, "efficiency_pct", values)
        if self.comfort is not None:
            comfort = check_finite("comfort", self.comfort, minimum=0.0)
            if comfort > 1.0:
                raise ValueError(f"comfort must be a fraction in [0, 1], got {comfort!r}")
            object.__setattr__(self, "comfort", comfort)

    def _check_lb2_scores(self) -> None:
        """LB2.0's scores against the LB2.0 messages, LB1.0's penalty and RC.

        Raises:
            InconsistentScoresError: P2 or RC contradicts them.
            ValueError: only one of the two fields, other keys, or a malformed message.
        """
        if (self.infractions_lb2 is None) != (self.scores_lb2 is None):
            raise ValueError("infractions_lb2 and scores_lb2 come together (both or neither)")
        if self.infractions_lb2 is None or self.scores_lb2 is None:
            return
        lists = _check_lists("infractions_lb2", self.infractions_lb2, LB2_INFRACTION_KEYS)
        object.__setattr__(self, "infractions_lb2", lists)
        if not isinstance(self.scores_lb2, Scores):
            raise ValueError(f"scores_lb2 must be a Scores, got {self.scores_lb2!r}")
        label = _record_label(self.index, self.route_id, self.seed)
        lb2 = self.scores_lb2
        if lb2.score_route != self.scores.score_route:
            raise InconsistentScoresError(
                f"{label}: scores_lb2.score_route {lb2.score_route!r} is not the route's RC "
                f"{self.scores.score_route!r}"
            )
        expected = self.scores.score_penalty * lb2_penalty_factor(lists)
        if not _close(lb2.score_penalty, expected):
            raise InconsistentScoresError(
                f"{label}: scores_lb2.score_penalty {lb2.score_penalty!r} does not match its "
                f"infractions (expected {expected:.10g})"
            )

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

    def lb2_outcome(self) -> Lb2Outcome | None:
        """The LB2.0 scoring view of this record, or None for a record without LB2.0 scores."""
        if self.infractions_lb2 is None or self.scores_lb2 is None:
            return None
        counts = {k: len(v) for k, v in self.infractions_lb2.items()}
        # Bench2Drive's success: no infraction message but the min-speed ones.
        any_infraction = any(self.infraction_counts.values()) or counts["scenario_timeouts"] > 0
        return Lb2Outcome(
            route_id=self.route_id,
            seed=self.seed,
            route_completion_pct=self.scores_lb2.score_route,
            score_penalty=self.scores_lb2.score_penalty,
            score_composed=self.scores_lb2.score_composed,
            route_length_m=self.meta.route_length,
            infraction_counts=counts,
            success=self.status == STATUS_COMPLETED and not any_infraction,
            efficiency=route_efficiency(self.efficiency_pct),
            comfort=self.comfort,
        )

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
            **self._lb2_json(),
        }

    def _lb2_json(self) -> dict[str, Any]:
        """``infractions_lb2``, ``scores_lb2``, ``efficiency_pct``, ``comfort`` (those it has)."""
        out: dict[str, Any] = {}
        if self.infractions_lb2 is not None and self.scores_lb2 is not None:
            out["infractions_lb2"] = {k: list(self.infractions_lb2[k]) for k in LB2_INFRACTION_KEYS}
            out["scores_lb2"] = self.scores_lb2.to_json()
        if self.efficiency_pct is not None:
            out["efficiency_pct"] = list(self.efficiency_pct)
        if self.comfort is not None:
            out["comfort"] = self.comfort
        return out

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
        scores_lb2 = None
        if data.get("scores_lb2") is not None:
            s2 = check_mapping("scores_lb2", data["scores_lb2"])
            for key in ("score_route", "score_penalty", "score_composed"):
                if key not in s2:
                    raise ValueError(f"scores_lb2 is missing {key!r}")
            scores_lb2 = Scores(s2["score_route"], s2["score_penalty"], s2["score_composed"])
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
            infractions_lb2=data.get("infractions_lb2"),
            scores_lb2=scores_lb2,
            efficiency_pct=data.get("efficiency_pct"),
            comfort=data.get("comfort"),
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


def _infraction_lists(
    events: Sequence[Event], offroad_m: float, offroad_pct: float
) -> dict[str, list[str]]:
    """The LB1.0 message lists: each event's message, one summary for the off-road driving."""
    infractions: dict[str, list[str]] = {k: [] for k in INFRACTION_KEYS}
    for e in events:
        # Off-road events mark excursions; LB1.0 records one summary message for the route.
        if e.type in INFRACTION_KEYS and e.type != "outside_route_lanes":
            infractions[e.type].append(e.message)
    if offroad_m > 0.0:
        infractions["outside_route_lanes"].append(outside_lanes_message(offroad_m, offroad_pct))
    return infractions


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
    efficiency_pct: Sequence[float] | None = None,
    comfort: float | None = None,
) -> RouteRecord:
    """Build a scored :class:`RouteRecord` from what the environment measured.

    The infraction lists hold each LB1.0 event's message (off-road events excepted); the off-road
    list holds one LB1.0 summary message when ``outside_route_lanes_m > 0``; the LB2.0 events'
    messages go to ``infractions_lb2``. Scores come from
    :func:`~pcsg_bench.leaderboard.metrics.route_scores` (LB2.0's: times
    :func:`~pcsg_bench.leaderboard.metrics_lb2.lb2_penalty_factor`), the status from
    :func:`route_status` (an agent exception ⇒ ``Failed - Agent crashed``, the text kept in
    ``error``).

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
        efficiency_pct: Bench2Drive's efficiency checkpoints [%], or None.
        comfort: Bench2Drive's comfort fraction, or None.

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
    infractions = _infraction_lists(events, offroad_m, offroad_pct)
    counts = {k: len(v) for k, v in infractions.items()}
    scores = Scores(**route_scores(route_completion_pct, counts, offroad_pct, completed))
    lb2 = {k: [e.message for e in events if e.type == k] for k in LB2_INFRACTION_KEYS}
    p2 = scores.score_penalty * lb2_penalty_factor(lb2)
    scores_lb2 = Scores(scores.score_route, p2, max(scores.score_route * p2, 0.0))
    return RouteRecord(
        index=index,
        route_id=route_id,
        status=route_status(completed, [e.type for e in events], error),
        infractions=infractions,
        scores=scores,
        meta=RouteMeta(route_length_m, duration_game, duration_system),
        seed=seed,
        suite=suite,
        agent=agent,
        route_completion_m=route_completion_m,
        outside_route_lanes_pct=offroad_pct,
        events=tuple(events),
        error=error,
        infractions_lb2=lb2,
        scores_lb2=scores_lb2,
        efficiency_pct=efficiency_pct,
        comfort=comfort,
    )


def record_from_episode(
    result: EpisodeResult, *, index: int, seed: int, suite: str, agent: str
) -> RouteRecord:
    """The scored :class:`RouteRecord` of one driven episode (:func:`pcsg_bench.rollout.run_episode`).

    An agent error fails the route; the off-road share and distance count only when both are
    positive (the env reports them from one measurement, so this only drops rounding dust).

    Args:
        result: The episode, as ``run_episode`` returns it.
        index: Position of this run in the evaluation.
        seed: Evaluation seed index.
        suite: Route suite name.
        agent: Agent name.
    """
    s = result.summary
    offroad = s["outside_route_lanes_m"] > 0 and s["outside_route_lanes_pct"] > 0
    return make_route_record(
        index=index,
        route_id=result.route_id,
        seed=seed,
        suite=suite,
        agent=agent,
        route_length_m=s["route_length"],
        route_completion_pct=s["route_completion"],
        route_completion_m=s["route_completion_m"],
        completed=s["status"] == RouteStatus.COMPLETED and result.error is None,
        outside_route_lanes_pct=s["outside_route_lanes_pct"] if offroad else 0.0,
        outside_route_lanes_m=s["outside_route_lanes_m"] if offroad else 0.0,
        events=[Event.from_json(e) for e in result.events],
        duration_game=result.duration_game,
        duration_system=result.duration_system,
        error=result.error,
        efficiency_pct=s.get("efficiency_pct"),
        comfort=s.get("comfort"),
    )
