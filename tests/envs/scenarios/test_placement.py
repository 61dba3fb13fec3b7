"""LB1.0's placement recipe: TransFuser's copies of the trigger points, LB1.0's matching rule,
type validity and sampling; the evaluation suites it makes."""

import math
from collections import Counter

import numpy as np
import pytest

from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import LB1_SCENARIOS, build_scenario
from pcsg_bench.envs.scenarios.geometry import next_turn
from pcsg_bench.envs.scenarios.placement import (
    TRIGGER_ANGLE,
    TRIGGER_THRESHOLD,
    candidates,
    lb1_scenarios,
    match_candidates,
)
from pcsg_bench.envs.scenarios.trigger_points import APPROACH_RANGE, trigger_points
from pcsg_bench.envs.suites import get_route, get_suite
from tests.conftest import tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route

# The scenarios of benchmark version 3's evaluation suites, per LB1.0 id: a change to the
# placement, the trigger points or a scenario's build changes the benchmark (bump its version).
TOWN05_LONG = {
    "Scenario1": 41,
    "Scenario3": 122,
    "Scenario4": 84,
    "Scenario7": 183,
    "Scenario8": 30,
    "Scenario9": 75,
    "Scenario10": 165,
}
TOWN05_SHORT = {
    "Scenario1": 62,
    "Scenario3": 149,
    "Scenario4": 35,
    "Scenario7": 200,
    "Scenario8": 24,
    "Scenario9": 40,
    "Scenario10": 157,
}


def test_every_trigger_point_has_36_copies_shifted_and_turned_as_transfusers_generator():
    town = tiny_town("signal")
    pts = trigger_points(town)
    x, y, yaw = candidates(town)
    assert len(x) == 36 * len(pts)
    k = 3
    cx, cy, ch = x[36 * k : 36 * (k + 1)], y[36 * k : 36 * (k + 1)], yaw[36 * k : 36 * (k + 1)]
    offsets = sorted(
        {(round(a - pts.x[k], 6), round(b - pts.y[k], 6)) for a, b in zip(cx, cy, strict=True)}
    )
    shifts = [(d, 0.0) for d in (-10, -5, 5, 10)] + [(0.0, d) for d in (-10, -5, 5, 10)]
    assert offsets == sorted([(0.0, 0.0), *((float(a), float(b)) for a, b in shifts)])
    turns = sorted({round(math.degrees(h - pts.yaw[k]) % 360) for h in ch})
    assert turns == [0, 90, 180, 270]


def test_approach_points_lie_13_to_21_m_before_a_stop_line():
    town = get_town("town05-like")
    pts = trigger_points(town)
    assert pts.approach.sum() >= len([u for u in town.road_lanes() if town.lane_info[u].ends_at])
    for x, y in zip(pts.x[pts.approach][:40], pts.y[pts.approach][:40], strict=True):
        hit = min(town.table.locate(x, y, 0.5), key=lambda h: abs(h.lateral))
        chain_end = hit.lane
        while town.lane_info[chain_end].ends_at is None:
            chain_end = town.lane_info[chain_end].successors[0]
        to_line = town.table.length[hit.lane] - hit.s
        lane = hit.lane
        while lane != chain_end:
            lane = town.lane_info[lane].successors[0]
            to_line += town.table.length[lane]
        assert APPROACH_RANGE[0] - 1e-6 <= to_line <= APPROACH_RANGE[1] + 1e-6


def test_matching_rule_2_m_and_10_degrees_first_route_point():
    town = tiny_town("signal")
    route = approach_route(town)
    i = 20
    px, py, h = route.dense[i, 0], route.dense[i, 1], route.dense_heading[i]
    nx, ny = -math.sin(h), math.cos(h)  # to the left of the route
    d_in, d_out = TRIGGER_THRESHOLD - 0.05, TRIGGER_THRESHOLD + 0.05
    a_in, a_out = TRIGGER_ANGLE - 0.01, TRIGGER_ANGLE + 0.01
    x = np.array([px + d_in * nx, px + d_out * nx, px, px, px + 0.3 * nx])
    y = np.array([py + d_in * ny, py + d_out * ny, py, py, py + 0.3 * ny])
    yaw = np.array([h, h, h + a_in, h + a_out, h + math.pi])
    matched = dict(match_candidates(route, x, y, yaw))
    assert set(matched) == {0, 2}  # too far, too turned, going the other way: no match
    assert matched[0] == i  # 1.95 m sideways of point i only
    assert matched[2] <= i  # the first route point within reach


def test_placed_scenarios_are_valid_deterministic_and_in_route_order():
    town = get_town("town05-like")
    route = get_route("town05-long-like", 3)
    bare = get_route("town05-short-like", 0)
    specs = lb1_scenarios(town, route)
    assert specs == lb1_scenarios(town, route) == list(route.scenarios)
    assert [s["at"] for s in specs] == sorted(s["at"] for s in specs)
    placed = []
    for spec in specs:
        assert spec["name"] in LB1_SCENARIOS
        sc = build_scenario(spec, route, town, placed)  # triggers within 1.5 m, buildable
        placed += sc.footprints()
        turn = next_turn(route, spec["at"])
        if spec["name"] == "Scenario8":
            assert sc.subtype() == "S8left" and turn == 0
        if spec["name"] == "Scenario9":
            assert sc.subtype() == "S9right" and turn == 1
        if spec["name"] == "Scenario4":
            assert turn in (0, 1)
    assert len({tuple(s["trigger"]) for s in specs}) == len(specs)
    assert bare.scenarios  # short routes get theirs too


@pytest.mark.parametrize(
    ("suite", "expected"), [("town05-long-like", TOWN05_LONG), ("town05-short-like", TOWN05_SHORT)]
)
def test_the_evaluation_suites_hold_lb1_scenarios_only_at_lb1_density(suite, expected):
    s = get_suite(suite)
    counts, km = Counter(), 0.0
    for rid in s.route_ids:
        route = get_route(s, rid)
        km += route.length / 1000.0
        counts.update(sc["name"] for sc in route.scenarios)
    assert dict(counts) == expected
    # At least 2 DynamicObjectCrossing and 1 VehicleTurningRoute per km (the LB1.0 estimate for
    # Town05 Long: about 9 and 5.5).
    assert counts["Scenario3"] / km >= 2.0 and counts["Scenario4"] / km >= 1.0
    assert s.background.pedestrian_density == 0.0


def test_nothing_lb1_places_stands_in_a_lane_of_the_road():
    # Debris is flat (driven over); the vending machines stand beyond the curb; walkers and
    # cyclists cross and go. No prop closes a lane of town05-long-like.
    town = get_town("town05-like")
    for rid in get_suite("town05-long-like").route_ids[:4]:
        route = get_route("town05-long-like", rid)
        placed = []
        for spec in route.scenarios:
            sc = build_scenario(spec, route, town, placed)
            placed += sc.footprints()
            if spec["name"] != "Scenario3":
                continue
            bx, by, _yaw = sc.blocker_pose
            for hit in town.table.locate(bx, by, 6.0):
                if town.lane_info[hit.lane].kind == "road":
                    half = 0.5 * town.table.width[hit.lane]
                    assert abs(hit.lateral) > half + 0.4, (rid, spec)  # its half depth: 0.45 m
