"""Tests of the criteria events and their LB1.0 messages (pcsg_bench.core.events)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcsg_bench.core.events import (
    Event,
    OtherActor,
    blocked_message,
    collision_message,
    make_event,
    outside_lanes_message,
    parse_outside_lanes_message,
    red_light_message,
    route_deviation_message,
    stop_message,
)


def test_messages_match_lb10_formats():
    assert (
        collision_message("walker.pedestrian", 1116, 307.61649, 195.2514)
        == "Agent collided against object with type=walker.pedestrian and id=1116 "
        "at (x=307.616, y=195.251, z=0.0)"
    )
    assert red_light_message(971, 341.25, 209.1, 0.104) == (
        "Agent ran a red light 971 at (x=341.25, y=209.1, z=0.104)"
    )
    assert stop_message(5, 1, -2) == "Agent ran a stop with id=5 at (x=1.0, y=-2.0, z=0.0)"
    assert outside_lanes_message(9, 17.2711) == (
        "Agent went outside its route lanes for about 9.0 meters (17.27% of the completed route)"
    )
    assert route_deviation_message(95.92, 165.673, 0.138) == (
        "Agent deviated from the route at (x=95.92, y=165.673, z=0.138)"
    )
    assert blocked_message(8.5411, 326.009) == "Agent got blocked at (x=8.541, y=326.009, z=0.0)"
    assert make_event("route_timeout", 300.0, (1, 2)).message == "Route timeout."
    assert parse_outside_lanes_message(outside_lanes_message(12.3456, 3.5)) == (12.346, 3.5)
    with pytest.raises(ValueError, match=r"not an LB1\.0"):
        parse_outside_lanes_message("Agent went off road")


def test_events_need_the_other_actor_where_lb10_names_it():
    with pytest.raises(ValueError, match="needs the other actor"):
        make_event("collisions_vehicle", 1.0, (0, 0))
    with pytest.raises(ValueError, match="event type"):
        make_event("speeding", 1.0, (0, 0))
    with pytest.raises(ValueError, match="position"):
        make_event("route_dev", 1.0, (0, 0, 0))
    e = make_event("red_light", 2.0, (3.0, 4.0), {"id": 3, "type": "traffic.traffic_light"})
    assert e.other == OtherActor(3, "traffic.traffic_light")
    assert Event.from_json(json.loads(json.dumps(e.to_json()))) == e


def test_numpy_inputs_are_converted_to_json_types():
    e = make_event(
        "collisions_vehicle",
        np.float32(2.5),
        np.array([1.25, -3.5], np.float32),
        {"id": np.int64(7), "type": "vehicle.car"},
    )
    assert e.position == (1.25, -3.5) and type(e.position[0]) is float
    assert e.other.id == 7 and type(e.other.id) is int
