"""Route records shared by the records and results tests (built with make_route_record)."""

from __future__ import annotations

from pcsg_bench.core.events import Event, make_event
from pcsg_bench.leaderboard.records import RouteRecord, make_route_record

VEH = {"id": 12, "type": "vehicle.car"}


def record(
    index: int,
    *,
    route_id: str = "route_00",
    seed: int = 0,
    length: float = 1000.0,
    rc: float = 100.0,
    completed: bool = True,
    events: list[Event] = (),
    offroad_m: float = 0.0,
    offroad_pct: float = 0.0,
    error: str | None = None,
    agent: str = "agent_a",
    efficiency_pct: list[float] | None = None,
    comfort: float | None = None,
) -> RouteRecord:
    return make_route_record(
        index=index,
        route_id=route_id,
        seed=seed,
        suite="mini",
        agent=agent,
        route_length_m=length,
        route_completion_pct=rc,
        route_completion_m=rc / 100.0 * length,
        completed=completed,
        outside_route_lanes_pct=offroad_pct,
        outside_route_lanes_m=offroad_m,
        events=list(events),
        duration_game=42.5,
        duration_system=1.25,
        error=error,
        efficiency_pct=efficiency_pct,
        comfort=comfort,
    )


def suite_records() -> list[RouteRecord]:
    rl = {"id": 1, "type": "traffic.traffic_light"}
    return [
        record(0, route_id="r0", seed=0, rc=100.0, events=[make_event("red_light", 5, (1, 1), rl)]),
        record(
            1,
            route_id="r1",
            seed=0,
            length=500.0,
            rc=20.0,
            completed=False,
            events=[
                make_event("collisions_vehicle", 3, (2, 2), VEH),
                make_event("vehicle_blocked", 190, (2, 2)),
            ],
            offroad_m=10.0,
            offroad_pct=8.0,
        ),
        record(2, route_id="r0", seed=1, rc=100.0),
        record(
            3,
            route_id="r1",
            seed=1,
            length=500.0,
            rc=50.0,
            completed=False,
            events=[make_event("route_dev", 40, (9, 9))],
        ),
    ]
