"""The vocabulary every layer shares: infraction keys, LB1.0 route statuses, criteria events and
their LB1.0 (and LB2.0) messages.

The criteria (:mod:`pcsg_bench.envs.criteria`) emit :class:`Event` objects, the route records
(:mod:`pcsg_bench.leaderboard.records`) store them and the metrics count them by
:data:`INFRACTION_KEYS`; all three import them from here, so this module imports nothing else of
pcsg-bench. Definitions and sources: ``docs/metrics.md``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from pcsg_bench.core.json_checks import check_finite, check_int, check_mapping, check_str, check_xy

__all__ = [
    "EVENT_TYPES",
    "INFRACTION_KEYS",
    "LB2_INFRACTION_KEYS",
    "ROUTE_TIMEOUT_MESSAGE",
    "SCENARIO_TIMEOUT_MESSAGE",
    "STATUS_CATEGORIES",
    "STATUS_CATEGORY",
    "Event",
    "OtherActor",
    "RouteStatus",
    "blocked_message",
    "collision_message",
    "make_event",
    "min_speed_message",
    "outside_lanes_message",
    "parse_min_speed_message",
    "parse_outside_lanes_message",
    "red_light_message",
    "route_deviation_message",
    "stop_message",
]

INFRACTION_KEYS: tuple[str, ...] = (
    "collisions_pedestrian",
    "collisions_vehicle",
    "collisions_layout",
    "red_light",
    "stop_infraction",
    "outside_route_lanes",
    "route_dev",
    "route_timeout",
    "vehicle_blocked",
)
"""The nine LB1.0 infraction keys, in LB1.0's ``RouteRecord`` / ``values`` order."""

LB2_INFRACTION_KEYS: tuple[str, ...] = ("min_speed_infractions", "scenario_timeouts")
"""The leaderboard-2.0 infraction keys on top of LB1.0's that pcsg-bench simulates (LB2.0
``statistics_manager.PENALTY_NAME_DICT`` names). LB2.0's ``yield_emergency_vehicle_infractions``
is not among them: no emergency vehicle is simulated."""

EVENT_TYPES: tuple[str, ...] = (*INFRACTION_KEYS, *LB2_INFRACTION_KEYS)
"""Every type a criteria event may have."""

# LB1.0 status strings (leaderboard_evaluator.py / statistics_manager.py, 0.9.10 era).
STATUS_COMPLETED = "Completed"
STATUS_FAILED = "Failed"
STATUS_TIMED_OUT = "Failed - Agent timed out"
STATUS_DEVIATED = "Failed - Agent deviated from the route"
STATUS_BLOCKED = "Failed - Agent got blocked"
STATUS_AGENT_CRASHED = "Failed - Agent crashed"
STATUS_AGENT_SETUP = "Failed - Agent couldn't be set up"
STATUS_SENSORS_INVALID = "Failed - Agent's sensors were invalid"
STATUS_SIMULATION_CRASHED = "Failed - Simulation crashed"

STATUS_CATEGORY: Mapping[str, str] = {
    STATUS_COMPLETED: "completed",
    STATUS_DEVIATED: "deviated",
    STATUS_BLOCKED: "blocked",
    STATUS_TIMED_OUT: "timed_out",
    STATUS_AGENT_CRASHED: "agent_error",
    STATUS_AGENT_SETUP: "agent_error",
    STATUS_SENSORS_INVALID: "agent_error",
    STATUS_SIMULATION_CRASHED: "failed",
    STATUS_FAILED: "failed",
}
"""Every valid route status mapped to the category counted in the status fractions."""

STATUS_CATEGORIES: tuple[str, ...] = (
    "completed",
    "deviated",
    "blocked",
    "timed_out",
    "agent_error",
    "failed",
)
"""Status-fraction categories: ``failed`` is a plain failure or a simulation crash."""


class RouteStatus:
    """The statuses a route has while the env runs it (LB1.0's strings)."""

    RUNNING = "Running"
    COMPLETED = STATUS_COMPLETED
    DEVIATED = STATUS_DEVIATED
    BLOCKED = STATUS_BLOCKED
    TIMEOUT = STATUS_TIMED_OUT


ROUTE_TIMEOUT_MESSAGE = "Route timeout."
SCENARIO_TIMEOUT_MESSAGE = "Agent timed out a scenario"  # LB2.0's ScenarioTimeoutTest

_COLLISION_KEYS = ("collisions_pedestrian", "collisions_vehicle", "collisions_layout")
_KEYS_NEEDING_OTHER = (*_COLLISION_KEYS, "red_light", "stop_infraction")
_MIN_SPEED_RE = re.compile(r"Average speed is (\d+(?:\.\d+)?)% of the surrounding traffic's one")
_OFFROAD_RE = re.compile(
    r"outside its route lanes for about (\d+(?:\.\d+)?(?:e[+-]?\d+)?) meters "
    r"\((\d+(?:\.\d+)?(?:e[+-]?\d+)?)% of the completed route\)"
)


# LB1.0 message formats (scenario_runner atomic_criteria / leaderboard statistics_manager).
def _num(value: float) -> float:
    # LB1.0 formats round(v, 3) with str.format: always a float repr such as "12.0", which
    # TransFuser's parser relies on (it extracts r"\d+\.\d+").
    return round(float(value), 3)


def _at(x: float, y: float, z: float = 0.0) -> str:
    return f"(x={_num(x)}, y={_num(y)}, z={_num(z)})"


def collision_message(other_type: str, other_id: int, x: float, y: float, z: float = 0.0) -> str:
    """``Agent collided against object with type=T and id=I at (x=…, y=…, z=…)``."""
    return (
        f"Agent collided against object with type={other_type} and id={other_id} at {_at(x, y, z)}"
    )


def red_light_message(light_id: int, x: float, y: float, z: float = 0.0) -> str:
    """``Agent ran a red light I at (x=…, y=…, z=…)``."""
    return f"Agent ran a red light {light_id} at {_at(x, y, z)}"


def stop_message(stop_id: int, x: float, y: float, z: float = 0.0) -> str:
    """``Agent ran a stop with id=I at (x=…, y=…, z=…)``."""
    return f"Agent ran a stop with id={stop_id} at {_at(x, y, z)}"


def outside_lanes_message(distance_m: float, pct: float) -> str:
    """``Agent went outside its route lanes for about D meters (P% of the completed route)``."""
    return (
        f"Agent went outside its route lanes for about {_num(distance_m)} meters "
        f"({round(float(pct), 2)}% of the completed route)"
    )


def route_deviation_message(x: float, y: float, z: float = 0.0) -> str:
    """``Agent deviated from the route at (x=…, y=…, z=…)``."""
    return f"Agent deviated from the route at {_at(x, y, z)}"


def blocked_message(x: float, y: float, z: float = 0.0) -> str:
    """``Agent got blocked at (x=…, y=…, z=…)``."""
    return f"Agent got blocked at {_at(x, y, z)}"


def min_speed_message(pct: float) -> str:
    """``Average speed is P% of the surrounding traffic's one`` (LB2.0's MinimumSpeedRouteTest,
    which rounds P to 2 decimals before it scores and writes it)."""
    return f"Average speed is {round(float(pct), 2)}% of the surrounding traffic's one"


def parse_min_speed_message(message: str) -> float:
    """The percentage [%] of an LB2.0 min-speed message.

    Raises:
        ValueError: when ``message`` is not in the LB2.0 format.
    """
    match = _MIN_SPEED_RE.fullmatch(message)
    if match is None:
        raise ValueError(f"not an LB2.0 min-speed message: {message!r}")
    return float(match.group(1))


def parse_outside_lanes_message(message: str) -> tuple[float, float]:
    """Distance [m] and percentage [%] from an LB1.0 off-road message.

    Raises:
        ValueError: when ``message`` is not in the LB1.0 format.
    """
    match = _OFFROAD_RE.search(message)
    if match is None:
        raise ValueError(f"not an LB1.0 outside-route-lanes message: {message!r}")
    return float(match.group(1)), float(match.group(2))


@dataclass(frozen=True)
class OtherActor:
    """The other party of an event: a vehicle/walker/prop (collisions), a light or a stop sign.

    Attributes:
        id: the actor's integer id in the world.
        type: its type id, LB1.0-style (``vehicle.*``, ``walker.pedestrian.*``, ``static.*``,
            ``traffic.traffic_light``, ``traffic.stop``).
    """

    id: int
    type: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", check_int("other.id", self.id))
        check_str("other.type", self.type)

    def to_json(self) -> dict[str, Any]:
        """``{"id", "type"}``."""
        return {"id": self.id, "type": self.type}

    @classmethod
    def from_json(cls, data: Any) -> OtherActor:
        """Inverse of :meth:`to_json`; ValueError on a malformed object."""
        data = check_mapping("other", data)
        return cls(id=data.get("id"), type=data.get("type"))


@dataclass(frozen=True)
class Event:
    """One timestamped criteria event of a route.

    Attributes:
        type: one of :data:`INFRACTION_KEYS`.
        time: simulated time since the route start [s].
        position: where it happened, world frame (x east, y north) [m].
        other: the other actor, or None (required for collisions, red lights, stop signs).
        message: LB1.0-style message (see :func:`make_event`).
    """

    type: str
    time: float
    position: tuple[float, float]
    other: OtherActor | None
    message: str

    def __post_init__(self) -> None:
        if self.type not in EVENT_TYPES:
            raise ValueError(f"event type must be one of {EVENT_TYPES}, got {self.type!r}")
        object.__setattr__(self, "time", check_finite("event time", self.time, minimum=0.0))
        object.__setattr__(self, "position", check_xy("event position", self.position))
        if self.other is not None and not isinstance(self.other, OtherActor):
            raise ValueError(f"event other must be an OtherActor or None, got {self.other!r}")
        if self.type in _KEYS_NEEDING_OTHER and self.other is None:
            raise ValueError(f"a {self.type} event needs the other actor (id and type)")
        check_str("event message", self.message)
        if self.type == "min_speed_infractions":
            pct = parse_min_speed_message(self.message)
            if pct >= 100.0:
                raise ValueError(f"a min-speed infraction needs a percentage < 100, got {pct!r}")

    def to_json(self) -> dict[str, Any]:
        """``{"type", "time", "position": [x, y], "other": {...} | null, "message"}``."""
        return {
            "type": self.type,
            "time": self.time,
            "position": [self.position[0], self.position[1]],
            "other": None if self.other is None else self.other.to_json(),
            "message": self.message,
        }

    @classmethod
    def from_json(cls, data: Any) -> Event:
        """Inverse of :meth:`to_json`; ValueError on a malformed object."""
        data = check_mapping("event", data)
        other = data.get("other")
        return cls(
            type=data.get("type"),
            time=data.get("time"),
            position=data.get("position"),
            other=None if other is None else OtherActor.from_json(other),
            message=data.get("message"),
        )


def make_event(
    type: str,
    time: float,
    position: Iterable[float],
    other: OtherActor | Mapping[str, Any] | None = None,
    percentage: float | None = None,
) -> Event:
    """An :class:`Event` with its LB1.0 message built from the type, position and other actor.

    Messages: collisions and red lights/stop signs as LB1.0 (id and type of ``other``);
    deviation and blocked ``... at (x, y, z)``; timeout ``Route timeout.``; an off-road event
    (an excursion's start; the route's LB1.0 off-road summary is built by
    :func:`~pcsg_bench.leaderboard.records.make_route_record`)
    ``Agent went outside its route lanes at (x, y, z)``; LB2.0's min-speed infraction
    (:func:`min_speed_message` of ``percentage``) and scenario timeout
    (:data:`SCENARIO_TIMEOUT_MESSAGE`).
    ``position`` is any length-2 sequence or array of reals (numpy scalars are converted).

    Raises:
        ValueError: on an unknown type, a bad position, a missing ``other`` where needed, or a
            min-speed event without a percentage in [0, 100).
    """
    if other is not None and not isinstance(other, OtherActor):
        other = OtherActor.from_json(other)
    if type in _KEYS_NEEDING_OTHER and other is None:
        raise ValueError(f"a {type} event needs the other actor (id and type)")
    x, y = check_xy("event position", position)
    if type in _COLLISION_KEYS:
        message = collision_message(other.type, other.id, x, y)
    elif type == "red_light":
        message = red_light_message(other.id, x, y)
    elif type == "stop_infraction":
        message = stop_message(other.id, x, y)
    elif type == "route_dev":
        message = route_deviation_message(x, y)
    elif type == "vehicle_blocked":
        message = blocked_message(x, y)
    elif type == "route_timeout":
        message = ROUTE_TIMEOUT_MESSAGE
    elif type == "outside_route_lanes":
        message = f"Agent went outside its route lanes at {_at(x, y)}"
    elif type == "min_speed_infractions":
        # Rounded first, as LB2.0 compares the rounded value with its success value 100.
        if percentage is None or not 0.0 <= round(float(percentage), 2) < 100.0:
            raise ValueError(
                f"a min-speed event needs a percentage in [0, 100), got {percentage!r}"
            )
        message = min_speed_message(percentage)
    elif type == "scenario_timeouts":
        message = SCENARIO_TIMEOUT_MESSAGE
    else:
        raise ValueError(f"event type must be one of {EVENT_TYPES}, got {type!r}")
    return Event(type=type, time=time, position=(x, y), other=other, message=message)
