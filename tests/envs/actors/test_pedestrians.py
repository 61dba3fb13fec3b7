"""Pedestrians: walk phases at signalised crosswalks, vehicles yielding to them."""

from pcsg_bench.envs.road.signals import GREEN
from tests.conftest import center_junction, empty_world, force_signal, tiny_town


def test_pedestrians_start_crossing_only_on_their_walk_phase():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    peds = world.pedestrians
    walkers = {}
    for arm in j.arms.values():
        edge = next(
            e for e in town.ped_edges if e.kind == "crosswalk" and e.crosswalk == arm.crosswalk
        )
        for forward in (True, False):
            p = peds.spawn(edge.id, 0.0, forward=forward, speed=1.4)
            p.crossing, p.waiting = False, True
            walkers[p.actor_id] = (p, arm.crosswalk)
    started = {}
    for _ in range(int(2 * j.cycle / world.dt)):
        waiting = {aid for aid, (p, _cw) in walkers.items() if p.waiting}
        world.step()
        for aid in waiting:
            p, cw = walkers[aid]
            if not p.waiting and aid not in started:
                started[aid] = world.time
                # The decision was taken during this step, at the time before it.
                assert world.signals.walk(cw, world.time - world.dt), "started on don't-walk"
    assert len(started) == len(walkers)  # everybody got a walk phase within two cycles


def test_turning_car_yields_to_a_pedestrian_on_the_crosswalk():
    town = tiny_town("signal")
    world = empty_world(town)
    j = center_junction(town)
    info = town.lane_info
    arm = next(iter(j.arms))
    conn = next(c for c in j.connectors if info[c].from_arm == arm and info[c].movement == "right")
    force_signal(world, j.id, arm, GREEN, hold=20.0)
    # A pedestrian standing in the middle of the connector's exit crosswalk.
    _cw, s_a, s_b = next(
        c for c in j.crossings[conn] if town.crosswalks[c[0]].arm == info[conn].to_arm
    )
    x, y, _ = town.table.pose(conn, 0.5 * (s_a + s_b))
    ped = world.pedestrians.spawn_scripted((x, y), (x, y), speed=0.0)
    lane = j.arms[arm].in_lanes[-1]
    car = world.traffic.new_vehicle(
        lane, town.table.length[lane] - 40.0, speed=8.0, next_connector=conn
    )
    for _ in range(200):
        world.step()
    assert world.pedestrian_hits_by_traffic == 0
    assert ped.down_until < 0 and car.speed < 0.1
    # Waiting at the stop line or inside the junction, before the crossing.
    assert car.lane_uid == lane or (car.lane_uid == conn and car.s + car.half_length < s_a + 0.5)
    world.pedestrians.remove(ped)  # the pedestrian leaves the road: the car goes on
    for _ in range(100):
        world.step()
    assert car.lane_uid not in (lane, conn)
