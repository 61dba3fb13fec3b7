"""Leaderboard criteria: scripted egos commit each infraction exactly once; routes end right."""

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.actors.pedestrians import PedestrianConfig
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.criteria import CriteriaConfig, RouteCriteria, RouteStatus
from pcsg_bench.envs.road.routes import RouteSpec, build_route
from pcsg_bench.envs.road.signals import GREEN, RED
from pcsg_bench.envs.suites import RouteSuite, get_suite, register_suite
from pcsg_bench.envs.world import World, WorldConfig
from tests.conftest import center_junction, force_signal, tiny_town


def make_env(route: str):
    env = gym.make(
        "PCSGUrban-v0", suite="smoke", route=route, vehicle_density=0.0, pedestrian_density=0.0
    )
    return env.unwrapped


def drive(env, agent=None, action=None, max_steps=4000):
    """Step until the episode ends; returns (infos, terminated, truncated)."""
    obs = env._observation()
    infos = []
    for _ in range(max_steps):
        a = agent.act(obs) if agent is not None else np.asarray(action, dtype=np.float32)
        obs, reward, term, trunc, info = env.step(a)
        assert reward == pytest.approx(sum(info["rewards"].values()))
        infos.append(info)
        if term or trunc:
            return infos, term, trunc
    raise AssertionError("episode did not end")


def events_of(infos, kind):
    return [e for info in infos for e in info["events"] if e["type"] == kind]


def follower(env, speed=7.0):
    agent = RouteFollower(speed)
    agent.bind(env)
    return agent


def test_running_a_red_light_gives_exactly_one_event():
    env = make_env("smoke/signal-left")
    env.reset(seed=0)
    j, arm, _ = env.route.junctions[0]
    force_signal(env.world, j, arm, RED, hold=25.0)
    infos, term, _ = drive(env, follower(env))
    assert term and infos[-1]["status"] == RouteStatus.COMPLETED
    red = events_of(infos, "red_light")
    assert len(red) == 1 and infos[-1]["infractions"]["red_light"] == 1
    assert red[0]["other"]["type"] == "traffic.traffic_light"
    assert events_of(infos, "stop_infraction") == []


def test_rolling_through_a_stop_sign_gives_one_stop_infraction():
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    infos, term, _ = drive(env, follower(env))
    assert term and infos[-1]["status"] == RouteStatus.COMPLETED
    assert len(events_of(infos, "stop_infraction")) == 1
    assert infos[-1]["infractions"]["red_light"] == 0


def test_stopping_at_the_stop_sign_serves_it():
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    j, arm, _ = env.route.junctions[0]
    lane = env.town_lane = env.world.town.junctions[j].arms[arm].in_lanes[-1]
    # Stop 1 m before the stop line (route metres), wait, then go on.
    line_s = float(env.route.dense_s[env.route.junction_spans()[0][0]])
    agent = RouteFollower(6.0, stop_at=line_s - 3.5)
    agent.bind(env)
    obs = env._observation()
    for _ in range(200):
        obs, *_ = env.step(agent.act(obs))
    assert env.world.ego.speed < 0.1 and env.criteria.stop_zone() is not None
    assert lane in [h.lane for h in env.world.ego_lane_hits]
    agent.stop_at = None
    infos, term, _ = drive(env, agent)
    assert term and infos[-1]["infractions"]["stop_infraction"] == 0


def test_hitting_a_pedestrian_is_a_pedestrian_collision():
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    x, y = env.route.dense[60]
    env.world.pedestrians.spawn_scripted((x, y), (x, y), speed=0.0)
    infos, _, _ = drive(env, follower(env, 6.0))
    hits = events_of(infos, "collisions_pedestrian")
    assert len(hits) == 1 and hits[0]["other"]["type"] == "walker.pedestrian"
    assert (
        events_of(infos, "collisions_vehicle") == [] and events_of(infos, "collisions_layout") == []
    )


def test_standing_still_gets_blocked_after_180_s():
    env = make_env("smoke/stop-right")  # timeout 0.8 * 245 + 5 = 201 s > 180 s
    env.reset(seed=0)
    assert env.criteria.timeout > 180.0
    infos, term, trunc = drive(env, action=[0.0, 0.0, 1.0])
    assert term and not trunc
    assert infos[-1]["status"] == RouteStatus.BLOCKED
    assert infos[-1]["time"] == pytest.approx(180.1, abs=0.11)
    assert len(events_of(infos, "vehicle_blocked")) == 1


def test_a_slow_route_times_out():
    env = make_env("smoke/signal-left")  # timeout 0.8 * 202 + 5 = 167 s < 180 s
    env.reset(seed=0)
    infos, term, trunc = drive(env, action=[0.0, 0.0, 1.0])
    assert trunc and not term
    assert infos[-1]["status"] == RouteStatus.TIMEOUT
    assert infos[-1]["time"] == pytest.approx(env.criteria.timeout, abs=0.11)


def test_driving_straight_past_the_turn_deviates():
    env = make_env("smoke/signal-left")
    env.reset(seed=0)
    j, arm, _ = env.route.junctions[0]
    force_signal(env.world, j, arm, RED, hold=1.0)  # whatever the light, we drive on
    env._observation()
    infos = []
    for _ in range(2000):
        v = env.world.ego.speed
        _obs, _, term, trunc, info = env.step([0.0, float(np.clip(8.0 - v, 0, 1)), 0.0])
        infos.append(info)
        if term or trunc:
            break
    assert term and infos[-1]["status"] == RouteStatus.DEVIATED
    assert len(events_of(infos, "route_dev")) == 1


def test_off_road_driving_is_measured():
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    env._observation()
    for _ in range(120):  # a gentle right curve onto the sidewalk
        _obs, _, term, trunc, info = env.step([0.25, 0.4, 0.0])
        if term or trunc:
            break
    assert info["outside_route_lanes_m"] > 0.0
    assert 0.0 < info["outside_route_lanes_pct"] <= 100.0
    assert len(events_of([info], "outside_route_lanes")) <= 1


def test_collision_deduplication():
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    world, crit = env.world, RouteCriteria(env.route, env.world)

    class Thing:
        def __init__(self, aid):
            self.actor_id = aid

    a, b, c = Thing(11), Thing(12), Thing(13)
    world.ego_collisions = [(a, "vehicle", "vehicle.car")]
    assert len(crit._update_collisions(0.0, 0.0)) == 1
    world.time += 1.0
    assert crit._update_collisions(0.5, 0.0) == []  # same actor within 5 s
    world.ego_collisions = [(b, "vehicle", "vehicle.car")]
    assert crit._update_collisions(1.0, 0.0) == []  # within 3 m of a registered collision
    world.ego_collisions = []
    crit._update_collisions(10.0, 0.0)  # > 5 m away: the registered location is forgotten
    world.ego_collisions = [(c, "static", "static.prop")]
    out = crit._update_collisions(1.0, 0.0)
    assert [e["type"] for e in out] == ["collisions_layout"]
    world.time += 10.0
    world.ego_collisions = [(a, "pedestrian", "walker.pedestrian")]
    assert [e["type"] for e in crit._update_collisions(20.0, 0.0)] == ["collisions_pedestrian"]


# ------------------------------------------------------------------ whole-approach sweeps
def _straight_route(town, junction, arm: str, before: float):
    """A route entering ``junction`` from ``arm`` ``before`` m ahead of the stop line, straight."""
    lane = junction.arms[arm].in_lanes[-1]  # the curb lane
    info = town.lane_info[lane]
    road = town.roads[info.road]
    s = road.length - before if info.direction == 0 else before
    spec = RouteSpec("sweep", town.name, start=(info.road, info.direction, 0, s), turns="S")
    return build_route(town, spec)


def _sweep_world(town):
    cfg = WorldConfig(
        traffic=TrafficConfig(vehicle_density=0.0), pedestrians=PedestrianConfig(density=0.0)
    )
    world = World(town, cfg, seed=0)
    # No lamp posts or sign posts: this is about the criteria, and a car on the sidewalk would
    # otherwise (rightly) stop at the first post.
    world.layout = []
    world._layout_grid = {}
    return world


def _drive_offset(world, route, offset: float, speed: float, stop_for: float = 0.0):
    """Drive straight through the route's junction ``offset`` m left of the lane centre at a
    constant ``speed``; with ``stop_for`` > 0, stand that long 3 m before the stop line first.
    Returns every event."""
    x0, y0 = route.dense[0]
    h = float(route.dense_heading[0])
    lx, ly = -math.sin(h), math.cos(h)
    world.spawn_ego(route.lanes[0], route.spans[0][0], speed=speed)
    ego = world.ego
    ego.position[:] = (x0 + offset * lx, y0 + offset * ly)
    world.ego_lane_hits = world.town.table.locate(x0 + offset * lx, y0 + offset * ly, 4.5)
    criteria = RouteCriteria(route, world)
    j = world.town.junctions[route.junctions[0][0]]
    line = float(route.dense_s[route.junction_spans()[0][0]])
    events, stood = [], 0.0
    for _ in range(3000):
        rx, ry = ego.rear_axle
        along = (rx - x0) * math.cos(h) + (ry - y0) * math.sin(h)
        look = max(8.0, 1.2 * ego.speed)
        ax = x0 + (along + look) * math.cos(h) + offset * lx
        ay = y0 + (along + look) * math.sin(h) + offset * ly
        alpha = (math.atan2(ay - ry, ax - rx) - ego.heading + math.pi) % (2 * math.pi) - math.pi
        wheel = math.atan(2.0 * ego.spec.wheelbase * math.sin(alpha) / look)
        steer = float(np.clip(-wheel / math.radians(ego.spec.max_wheel_angle_deg), -1, 1))
        target = speed
        if stop_for > 0 and stood < stop_for and along + ego.spec.rear_axle_offset > line - 6.0:
            target = 0.0
            stood += world.dt if ego.speed < 0.05 else 0.0
        err = target - ego.speed
        throttle = float(np.clip(0.5 + err, 0, 1)) if target > 0 else 0.0
        brake = float(np.clip(-err, 0, 1)) if target == 0 or err < -0.5 else 0.0
        world.step((steer, throttle, brake))
        events += criteria.update()
        if math.hypot(ego.position[0] - j.center[0], ego.position[1] - j.center[1]) > 25.0 and (
            along > line
        ):
            break
    return events


@pytest.mark.parametrize("speed", [3.0, 8.0, 14.0, 20.0])
@pytest.mark.parametrize(
    ("control", "event", "other"),
    [("signal", "red_light", "stop_infraction"), ("all_way_stop", "stop_infraction", "red_light")],
)
def test_every_crossing_counts_once_whatever_the_offset(control, event, other, speed):
    """Forced red / an unserved stop sign: one event per crossing, curb to oncoming lane."""
    town = tiny_town(control, seed=3)
    junction = center_junction(town)
    for offset in (-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0):
        world = _sweep_world(town)
        route = _straight_route(town, junction, "W", before=35.0)
        if control == "signal":
            force_signal(world, junction.id, "W", RED, hold=35.0 / speed + 8.0)
        kinds = [e["type"] for e in _drive_offset(world, route, offset, speed)]
        assert kinds.count(event) == 1, (offset, speed, kinds)
        assert other not in kinds


def test_no_red_light_on_green_whatever_the_offset():
    town = tiny_town("signal", seed=3)
    junction = center_junction(town)
    for offset in (-3.0, 0.0, 3.0):
        world = _sweep_world(town)
        route = _straight_route(town, junction, "W", before=35.0)
        force_signal(world, junction.id, "W", GREEN, hold=15.0)
        kinds = [e["type"] for e in _drive_offset(world, route, offset, 8.0)]
        assert "red_light" not in kinds, (offset, kinds)


def test_a_full_stop_in_the_zone_serves_the_sign_whatever_the_offset():
    town = tiny_town("all_way_stop", seed=3)
    junction = center_junction(town)
    for offset in (-3.0, -1.0, 0.0, 2.0, 3.0):
        world = _sweep_world(town)
        route = _straight_route(town, junction, "W", before=35.0)
        kinds = [e["type"] for e in _drive_offset(world, route, offset, 6.0, stop_for=1.0)]
        assert "stop_infraction" not in kinds, (offset, kinds)


def test_off_road_percentage_is_route_progress_outside_the_lanes():
    """Known answer: outside the lanes for exactly the route metres 40-70 of the first 100."""
    env = make_env("smoke/stop-right")
    env.reset(seed=0)
    crit = env.criteria
    route = env.route
    outside = {"now": False}
    crit.is_outside = lambda ego: (outside["now"], False)  # the lane test is tested elsewhere
    ego = env.world.ego
    for i in range(1, 101):
        # Teleport along the route: the ego passes dense point i each step.
        ego.position[:] = route.dense[i] + 0.01 * np.array(
            [math.cos(route.dense_heading[i]), math.sin(route.dense_heading[i])]
        )
        ego.heading = float(route.dense_heading[i])
        outside["now"] = 40 < i <= 70
        crit.update()
    assert crit.progress_m == pytest.approx(float(route.dense_s[100]))
    assert crit.outside_m == pytest.approx(float(route.dense_s[70] - route.dense_s[40]))
    assert crit.outside_pct == pytest.approx(100.0 * crit.outside_m / crit.progress_m)
    # Standing still off-road adds nothing: the measure is route progress, not the odometer.
    outside["now"] = True
    for _ in range(20):
        crit.update()
    assert crit.outside_m == pytest.approx(float(route.dense_s[70] - route.dense_s[40]))


def test_lb2_route_timeout_starts_at_300_s_and_grows_with_progress():
    """LB2.0's RouteTimeoutBehavior: 300 s, plus per metre advanced 1 / (10 % of 11 m/s)."""
    smoke = get_suite("smoke")
    register_suite(replace(smoke, name="smoke-lb2", leaderboard="2.0"), overwrite=True)
    env = gym.make(
        "PCSGUrban-v0",
        suite="smoke-lb2",
        route="smoke/stop-right",
        vehicle_density=0.0,
        pedestrian_density=0.0,
        criteria=CriteriaConfig(blocked_time=1e5),  # never blocked: the timeout ends it
    ).unwrapped
    obs, _ = env.reset(seed=0)
    crit = env.criteria
    assert crit.config.rules == "lb2" and crit.timeout == 300.0
    agent = follower(env)
    for _ in range(100):
        obs = env.step(agent.act(obs))[0]
    per_m = 1.0 / (0.1 * env.world.town.spec.speed_limit)
    assert crit.progress_m > 20.0
    assert crit.timeout == pytest.approx(300.0 + per_m * crit.progress_m)
    # Standing, it times out at what it has earned, far beyond LB1.0's 0.8 s/m × L + 5 s.
    drive(env, action=[0.0, 0.0, 1.0], max_steps=6000)  # it still rolls a few metres
    assert crit.status == RouteStatus.TIMEOUT
    assert env.world.time == pytest.approx(crit.timeout, abs=0.15)
    assert crit.timeout == pytest.approx(300.0 + per_m * crit.progress_m)
    assert crit.timeout > 0.8 * env.route.length + 5.0
    with pytest.raises(ValueError, match="rules"):
        CriteriaConfig(rules="lb3")
    with pytest.raises(ValueError, match="leaderboard"):
        RouteSuite("x", "x", smoke.routes, leaderboard="3.0")
