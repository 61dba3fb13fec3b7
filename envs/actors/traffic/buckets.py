"""What the traffic's per-lane buckets hold: road users' extents along a lane."""

from __future__ import annotations

from pcsg_bench.envs.actors.base import RoadUser

__all__ = ["INF", "LEADER_MATCH", "Entry"]

INF = float("inf")
LEADER_MATCH = 0.5  # [m] the leader is the static obstacle when their gaps agree within this


class Entry:
    """A road user's extent along one lane (bucket element)."""

    __slots__ = ("actor", "front", "rear", "speed")

    def __init__(self, rear: float, front: float, speed: float, actor: RoadUser) -> None:
        self.rear = rear
        self.front = front
        self.speed = speed
        self.actor = actor
