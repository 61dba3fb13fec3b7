"""Procedural towns: determinism, topology, junction furniture, the named catalogue."""

import json

import numpy as np
import pytest

from pcsg_bench.envs.road.town import CONTROL_KINDS, TownSpec, build_town
from pcsg_bench.envs.road.towns import (
    HELD_OUT_TOWNS,
    TOWN_SPECS,
    TRAINING_TOWNS,
    get_town,
    get_town_spec,
)
from tests.conftest import center_junction, tiny_town


def test_same_spec_same_town():
    spec = TownSpec(name="det", seed=3, columns=4, rows=3)
    a, b = build_town(spec), build_town(spec)
    assert len(a.lanes) == len(b.lanes)
    np.testing.assert_array_equal(a.table.gx, b.table.gx)
    np.testing.assert_array_equal(a.buildings, b.buildings)
    assert [j.control for j in a.junctions] == [j.control for j in b.junctions]
    c = build_town(TownSpec(name="det", seed=4, columns=4, rows=3))
    assert (
        not np.array_equal(a.table.gx[:50], c.table.gx[:50])
        or a.buildings.shape != c.buildings.shape
    )


def test_held_out_town_has_every_control_and_many_junctions():
    town = get_town("town05-like")
    assert len(town.junctions) >= 20
    assert {j.control for j in town.junctions} == set(CONTROL_KINDS)
    assert sum(r.length for r in town.roads) > 5000.0  # several km of street
    assert {r.n_lanes for r in town.roads} == {1, 2}
    assert any(getattr(town.lanes[u], "radius", None) for u in town.road_lanes())  # curved roads


def test_training_towns_are_distinct():
    assert len(TRAINING_TOWNS) >= 6
    assert set(TRAINING_TOWNS).isdisjoint(HELD_OUT_TOWNS)
    sizes = {name: round(get_town(name).total_lane_length()) for name in TRAINING_TOWNS}
    assert len(set(sizes.values())) == len(TRAINING_TOWNS)


def test_unknown_town_lists_valid_names():
    with pytest.raises(ValueError, match="town05-like"):
        get_town_spec("town99")


def test_invalid_spec_is_rejected():
    with pytest.raises(ValueError, match="columns"):
        TownSpec(columns=2)
    with pytest.raises(ValueError, match="control_weights"):
        TownSpec(control_weights=(1, 0, 0))


def test_connectors_keep_lanes_and_join_their_roads():
    town = tiny_town("signal", two_lane=True)
    table, info = town.table, town.lane_info
    j = center_junction(town)
    for c in j.connectors:
        ci = info[c]
        (src,), (dst,) = ci.predecessors, ci.successors
        # Continuity: the connector starts where its approach lane ends and ends where the exit starts.
        np.testing.assert_allclose(
            table.pose(c, 0.0)[:2], table.pose(src, table.length[src])[:2], atol=0.02
        )
        np.testing.assert_allclose(
            table.pose(c, table.length[c])[:2], table.pose(dst, 0.0)[:2], atol=0.02
        )
        if ci.movement == "straight":
            assert info[src].lane_pos == info[dst].lane_pos
        elif ci.movement == "left":
            assert info[src].lane_pos == 0  # turn left from the inner lane
        else:
            assert info[src].lane_pos == info[src].n_lanes - 1  # turn right from the curb lane
    # Straight movements keep the lane count: one connector per lane.
    for a in j.arms:
        straight = [
            c for c in j.connectors if info[c].from_arm == a and info[c].movement == "straight"
        ]
        assert len(straight) == j.arms[a].n_lanes == 2


def test_stop_lines_crosswalks_and_controls():
    for control in ("signal", "all_way_stop", "two_way_stop", "priority", "priority_right"):
        town = tiny_town(control)
        j = center_junction(town)
        assert j.control == control
        for arm in j.arms.values():
            # The stop line spans the incoming lanes and the lanes end on it.
            end = town.table.pose(arm.in_lanes[0], town.table.length[arm.in_lanes[0]])[:2]
            line = arm.stop_line
            u, w = line[1] - line[0], np.asarray(end) - line[0]
            d = (u[0] * w[1] - u[1] * w[0]) / np.linalg.norm(u)
            assert abs(d) < 1e-6
            assert np.linalg.norm(line[1] - line[0]) == pytest.approx(
                arm.n_lanes * town.spec.lane_width
            )
            assert arm.crosswalk >= 0
            assert (arm.signal_head is not None) == (control == "signal")
            stop = control == "all_way_stop" or (control == "two_way_stop" and not arm.major)
            assert arm.stop_controlled == stop
        if control in ("two_way_stop", "priority"):
            assert sum(a.major for a in j.arms.values()) == 2
        if control == "signal":
            assert sorted(a for phase in j.phases for a in phase) == sorted(j.arms)


def test_sidewalks_and_props_stay_off_the_carriageway():
    town = get_town("town01-like")
    table = town.table
    for e in town.ped_edges:
        if e.kind != "sidewalk":
            continue
        for p in e.points[:: max(1, len(e.points) // 8)]:
            for hit in table.locate(float(p[0]), float(p[1]), max_lateral=3.0):
                assert abs(hit.lateral) > table.width[hit.lane] / 2 + 0.5
    for cx, cy, hl, hw, _yaw, _h in town.buildings:
        for x, y in ((cx, cy), (cx - hl, cy - hw), (cx + hl, cy + hw)):
            assert not table.locate(float(x), float(y), max_lateral=4.0)
    assert len(town.crosswalks) == sum(len(j.arms) for j in town.junctions)
    assert all(TOWN_SPECS[n].name == n for n in TOWN_SPECS)


def test_spec_dict_round_trip():
    for spec in TOWN_SPECS.values():
        again = TownSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
        assert again == spec and isinstance(again.control_weights, tuple)
    assert TownSpec.from_dict({"name": "x", "seed": 2}) == TownSpec(name="x", seed=2)
    with pytest.raises(ValueError, match="unknown town spec keys"):
        TownSpec.from_dict({"colums": 4})
    with pytest.raises(ValueError, match="'columns' has the wrong type"):
        TownSpec.from_dict({"columns": 4.5})
    with pytest.raises(ValueError, match="'control_weights' has the wrong type"):
        TownSpec.from_dict({"control_weights": [1, "a", 0, 0, 0]})
