"""Lane geometry: the turn lane and the sampled lane table."""

import math

import numpy as np
import pytest
from highway_env.road.lane import StraightLane

from pcsg_bench.envs.road.frame import circular_lane
from pcsg_bench.envs.road.lanes import LaneTable, TurnLane


def test_turn_lane_meets_both_ends_tangentially():
    # From heading east at (0, -5.25) to heading south at (13, -1.75 - 13): a right turn with a stub.
    lane = TurnLane((-13.0, -5.25), 0.0, (-1.75, -13.0), -math.pi / 2, width=3.5)
    np.testing.assert_allclose(lane.position(0.0, 0.0), (-13.0, -5.25), atol=1e-9)
    np.testing.assert_allclose(lane.position(lane.length, 0.0), (-1.75, -13.0), atol=1e-9)
    assert lane.heading_at(0.0) == pytest.approx(0.0)
    assert lane.heading_at(lane.length) == pytest.approx(-math.pi / 2)
    assert lane.radius == pytest.approx(7.75)
    assert lane.stub1 == pytest.approx(3.5) and lane.stub2 == pytest.approx(0.0)
    assert lane.length == pytest.approx(3.5 + 7.75 * math.pi / 2)


def test_turn_lane_local_coordinates_round_trip():
    lane = TurnLane((0.0, 0.0), math.pi / 2, (-20.0, 12.0), math.pi, width=3.5)  # left turn
    for s in np.linspace(0.0, lane.length, 17):
        for lat in (-1.5, 0.0, 1.2):
            p = lane.position(s, lat)
            s2, lat2 = lane.local_coordinates(p)
            assert s2 == pytest.approx(s, abs=1e-6)
            assert lat2 == pytest.approx(lat, abs=1e-6)
    # Positive lateral is to the driver's left (y-up world frame).
    assert lane.position(0.0, 1.0)[0] == pytest.approx(-1.0)


def test_turn_lane_rejects_unreachable_end():
    with pytest.raises(ValueError, match="turn"):
        TurnLane((0, 0), 0.0, (10, 0), 0.0)  # no turn
    with pytest.raises(ValueError, match="reachable"):
        TurnLane((0, 0), 0.0, (-10, 10), math.pi / 2)  # behind the start


def test_lane_table_matches_exact_lanes():
    lanes = [
        StraightLane((0, 0), (50, 10), width=3.5),
        circular_lane((0, 0), 20.0, 0.0, math.pi / 2, 3.5, 10.0),  # counter-clockwise
        circular_lane((0, 0), 20.0, math.pi / 2, -math.pi / 2, 3.5, 10.0),  # clockwise
        TurnLane((0.0, 0.0), 0.0, (15.0, 10.0), math.pi / 2, width=3.5),
    ]
    table = LaneTable(lanes)
    for uid, lane in enumerate(lanes):
        for s in np.linspace(0.0, lane.length, 23):
            x, y, h = table.pose(uid, s, 0.7)
            np.testing.assert_allclose((x, y), lane.position(s, 0.7), atol=0.01)
            assert math.cos(h - lane.heading_at(s)) == pytest.approx(1.0, abs=1e-4)
        xs, ys, _ = table.poses(np.full(5, uid), np.linspace(0, lane.length, 5), 0.0)
        exact = np.array([lane.position(s, 0.0) for s in np.linspace(0, lane.length, 5)])
        np.testing.assert_allclose(np.stack([xs, ys], 1), exact, atol=0.01)
    # The arc built counter-clockwise turns left: heading grows.
    assert lanes[1].heading_at(lanes[1].length) > lanes[1].heading_at(0.0)


def test_locate_finds_the_lane_under_a_point():
    lanes = [
        StraightLane((0, 0), (100, 0), width=3.5),
        StraightLane((0, 3.5), (100, 3.5), width=3.5),
    ]
    table = LaneTable(lanes)
    hits = table.locate(40.0, 0.5, max_lateral=3.5)
    assert [h.lane for h in hits] == [0, 1]
    assert hits[0].s == pytest.approx(40.0, abs=1e-6)
    assert hits[0].lateral == pytest.approx(0.5, abs=1e-6)
    assert table.locate(40.0, 0.5, max_lateral=2.0)[0].lane == 0
    assert len(table.locate(40.0, 0.5, max_lateral=2.0)) == 1
    assert table.locate(40.0, 30.0) == []
