"""Background vehicles: red lights, stop signs, right of way, never reversing."""

import pytest

from pcsg_bench.envs.road.signals import GREEN, RED
from tests.conftest import center_junction, empty_world, force_signal, tiny_town


def straight_connector(town, junction, arm):
    info = town.lane_info
    return next(
        c for c in junction.connectors if info[c].from_arm == arm and info[c].movement == "straight"
    )


def approach(world, junction, arm, distance: float, speed: float):
    """Spawn a car on ``arm``'s incoming lane ``distance`` m before the stop line, going straight."""
    lane = junction.arms[arm].in_lanes[0]
    length = world.town.table.length[lane]
    conn = straight_connector(world.town, junction, arm)
    return world.traffic.new_vehicle(lane, length - distance, speed=speed, next_connector=conn)


def front_to_line(world, v, lane):
    return world.town.table.length[lane] - v.s - v.half_length


def test_car_stops_behind_a_red_line_and_goes_on_green():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    arm = next(iter(j.arms))
    force_signal(world, j.id, arm, RED, hold=15.0)
    lane = j.arms[arm].in_lanes[0]
    v = approach(world, j, arm, 60.0, 9.0)
    min_gap, went_on = float("inf"), None
    for _ in range(1200):
        world.step()
        state = world.signals.state(j.id, arm, world.time)
        if v.lane_uid == lane and state == RED:
            min_gap = min(min_gap, front_to_line(world, v, lane))
        elif went_on is None:
            went_on = world.time
            assert state == GREEN  # it entered the junction only on green
        assert v.speed >= 0.0
        if went_on is not None:
            break
    assert 0.0 <= min_gap <= 2.0  # stopped right before the line
    assert went_on is not None
    assert world.traffic.red_light_runs == 0 and world.traffic.reverse_events == 0


def test_car_serves_a_stop_sign_then_goes():
    town = tiny_town("all_way_stop")
    world = empty_world(town)
    j = center_junction(town)
    arm = next(iter(j.arms))
    lane = j.arms[arm].in_lanes[0]
    v = approach(world, j, arm, 50.0, 9.0)
    stopped_at, entered = None, None
    for _ in range(400):
        world.step()
        if v.lane_uid == lane and v.speed < 0.1 and stopped_at is None:
            stopped_at = world.time
            assert 0.0 <= front_to_line(world, v, lane) <= 3.0
        if v.lane_uid != lane:
            entered = world.time
            break
    assert stopped_at is not None, "never came to a full stop"
    assert entered is not None and entered - stopped_at >= world.traffic.config.stop_hold


def test_all_way_stop_first_come_first_served():
    town = tiny_town("all_way_stop")
    world = empty_world(town)
    j = center_junction(town)
    arms = list(j.arms)
    a, b = arms[0], arms[1]  # perpendicular approaches
    first = approach(world, j, a, 25.0, 6.0)
    second = approach(world, j, b, 45.0, 6.0)
    order = []
    lanes = {first: j.arms[a].in_lanes[0], second: j.arms[b].in_lanes[0]}
    for _ in range(600):
        world.step()
        for v in (first, second):
            if v not in order and v.lane_uid != lanes[v]:
                order.append(v)
        if len(order) == 2:
            break
    assert order == [first, second]
    assert world.background_crashes == 0


def test_minor_road_yields_to_the_major_road():
    town = tiny_town("priority")
    world = empty_world(town)
    j = center_junction(town)
    major = next(a for a, arm in j.arms.items() if arm.major)
    minor = next(a for a, arm in j.arms.items() if not arm.major)
    m = approach(world, j, major, 40.0, 9.0)
    y = approach(world, j, minor, 15.0, 6.0)  # closer, but must yield
    lanes = {m: j.arms[major].in_lanes[0], y: j.arms[minor].in_lanes[0]}
    order = []
    for _ in range(600):
        world.step()
        for v in (m, y):
            if v not in order and v.lane_uid != lanes[v]:
                order.append(v)
        if len(order) == 2:
            break
    assert order == [m, y]
    assert world.background_crashes == 0


@pytest.mark.parametrize(
    "control", ["signal", "all_way_stop", "two_way_stop", "priority", "priority_right"]
)
def test_busy_junction_without_crashes_or_gridlock(control):
    from dataclasses import replace

    from pcsg_bench.envs.world import World

    town = tiny_town(control, two_lane=True)
    base = empty_world(town).config
    cfg = replace(base, traffic=replace(base.traffic, vehicle_density=25.0))
    world = World(town, cfg, seed=3)
    world.spawn_ego(town.road_lanes()[0], 5.0)
    x0, y0, _, _ = town.bounds
    world.ego.position[:] = (x0 + 5.0, y0 + 5.0)
    world.ego_lane_hits = []
    world.focus = (0.5 * (x0 + town.bounds[2]), 0.5 * (y0 + town.bounds[3]))
    world.populate()
    assert len(world.traffic.vehicles) > 20
    moved = {v.actor_id: 0.0 for v in world.traffic.vehicles}
    for _ in range(1800):  # 3 minutes
        world.step()
        for v in world.traffic.vehicles:
            moved[v.actor_id] = moved.get(v.actor_id, 0.0) + v.speed * world.dt
    assert world.background_crashes == 0
    assert world.traffic.reverse_events == 0
    speeds = sorted(v.speed for v in world.traffic.vehicles)
    assert (
        speeds[len(speeds) // 2] > 0.5 or sum(moved.values()) / len(moved) > 300.0
    )  # traffic flows


def _obstacle_ahead(world, lane, s):
    from pcsg_bench.envs.scenarios.parked_obstacle import place_broken_down_car

    x, y, h = world.town.table.pose(lane, s)
    place_broken_down_car(world, x, y, h)


@pytest.mark.parametrize("kind", ["vehicle", "cyclist"])
def test_traffic_gets_round_a_static_obstacle_from_a_standstill(kind):
    """A car (or cyclist) stopped right behind a broken-down car moves over and passes it."""
    from pcsg_bench.envs.actors.base import ActorKind

    town = tiny_town("signal", two_lane=True)
    world = empty_world(town)
    info, table = town.lane_info, town.table
    lane = max(
        (u for u in town.road_lanes() if info[u].left is not None), key=lambda u: table.length[u]
    )
    at = table.length[lane] - 25.0
    _obstacle_ahead(world, lane, at)
    # Standing 1 m behind the cones (the car's far cone is 6.5 m behind its centre).
    kind_ = ActorKind.CAR if kind == "vehicle" else ActorKind.CYCLIST
    v = world.traffic.new_vehicle(lane, at - 6.5 - 0.2 - 3.5, speed=0.0, kind=kind_)
    world.focus = (float(v.position[0]), float(v.position[1]))
    start_lane = v.lane_uid
    for _ in range(400):
        world.step()
    assert v in world.traffic.vehicles  # not removed: it found its way round
    assert v.lane_uid != start_lane or v.s > at + 3.0
    assert world.background_crashes == 0
    assert world.traffic.max_static_wait < 10.0


def test_nothing_waits_behind_an_obstacle_for_ever():
    """Single-lane street: no way round, so the vehicle gives up after static_patience."""
    town = tiny_town("signal")
    world = empty_world(town)
    table = town.table
    lane = next(u for u in town.road_lanes() if table.length[u] > 80.0)
    _obstacle_ahead(world, lane, 50.0)
    v = world.traffic.new_vehicle(lane, 20.0, speed=5.0)
    world.focus = (float(v.position[0]), float(v.position[1]))
    patience = world.traffic.config.static_patience
    for _ in range(int((patience + 20.0) / world.dt)):
        world.step()
    assert v not in world.traffic.vehicles
    assert world.traffic.static_removals == 1
    assert patience - 1.0 <= world.traffic.max_static_wait <= patience + 0.2
