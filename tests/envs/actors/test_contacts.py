"""Solid contacts: overlap geometry, and no step ends with the ego inside a solid."""

import math

import gymnasium as gym
import numpy as np
import pytest

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.actors.base import Pedestrian
from pcsg_bench.envs.actors.contacts import Footprint, footprint, penetration
from pcsg_bench.envs.criteria import RouteStatus

MAX_OVERLAP = 0.05  # [m] the acceptance bound on any overlap at the end of a step


def test_penetration_of_axis_aligned_boxes_is_the_overlap_and_points_apart():
    a = Footprint(0.0, 0.0, 0.0, 2.0, 1.0)
    b = Footprint(3.7, 0.5, 0.0, 2.0, 1.0)  # 0.3 m overlap along x, 1.5 m along y
    pen = penetration(a, b)
    assert pen.depth == pytest.approx(0.3)
    assert (pen.nx, pen.ny) == pytest.approx((-1.0, 0.0))
    back = penetration(b, a)
    assert back.depth == pytest.approx(0.3) and back.nx == pytest.approx(1.0)


def test_penetration_is_zero_apart_and_when_touching():
    a = Footprint(0.0, 0.0, 0.0, 2.0, 1.0)
    assert penetration(a, Footprint(4.0, 0.0, 0.0, 2.0, 1.0)).depth == 0.0  # touching
    assert penetration(a, Footprint(10.0, 0.0, 0.3, 2.0, 1.0)).depth == 0.0
    # A 1 m square turned 45° reaches sqrt(0.5) m towards ``a``: apart at x = 3, 0.207 m in at 2.5.
    assert penetration(a, Footprint(3.0, 0.0, math.pi / 4, 0.5, 0.5)).depth == 0.0
    diag = Footprint(2.5, 0.0, math.pi / 4, 0.5, 0.5)
    assert penetration(a, diag).depth == pytest.approx(2.0 + math.sqrt(0.5) - 2.5)


def test_penetration_separates_after_moving_by_depth():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = Footprint(*rng.uniform(-1, 1, 2), rng.uniform(-3, 3), *rng.uniform(0.3, 2.5, 2))
        b = Footprint(*rng.uniform(-1, 1, 2), rng.uniform(-3, 3), *rng.uniform(0.3, 2.5, 2))
        pen = penetration(a, b)
        if pen.depth == 0.0:
            continue
        moved = Footprint(
            a.x + (pen.depth + 1e-6) * pen.nx,
            a.y + (pen.depth + 1e-6) * pen.ny,
            a.yaw,
            a.half_length,
            a.half_width,
        )
        assert penetration(moved, b).depth == 0.0


def _env(suite: str = "smoke", route: str = "smoke/signal-left"):
    return gym.make(
        "PCSGUrban-v0", suite=suite, route=route, vehicle_density=0.0, pedestrian_density=0.0
    ).unwrapped


def _max_overlap(world) -> float:
    me = footprint(world.ego)
    worst = 0.0
    for other in world._ego_candidates():
        if isinstance(other, Pedestrian):
            continue
        worst = max(worst, penetration(me, footprint(other)).depth)
    return worst


def test_full_throttle_into_an_obstacle_stops_at_it_and_gets_blocked():
    # A long route, so that its timeout comes after the 180 s of the blocked criterion.
    env = _env("town05-long-like", "town05-long-like/09")
    env.reset(seed=0)
    ego = env.world.ego
    x, y, h = float(ego.position[0]), float(ego.position[1]), ego.heading
    env.world.add_obstacle(
        x + 15.0 * math.cos(h), y + 15.0 * math.sin(h), h, 4.6, 1.9, 1.5, "broken_down_car"
    )
    start = np.array([x, y])
    collisions = 0
    for _ in range(3000):
        _, _, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))
        collisions += sum(e["type"] == "collisions_layout" for e in info["events"])
        assert _max_overlap(env.world) <= MAX_OVERLAP
        if term or trunc:
            break
    assert info["status"] == RouteStatus.BLOCKED
    assert collisions == 1  # de-duplicated: one contact area, one actor
    # Stopped with its front at the obstacle's rear: 15 m - (2.45 + 2.3) m from the start.
    travelled = float(np.hypot(*(env.world.ego.position - start)))
    assert travelled == pytest.approx(15.0 - 0.5 * 4.9 - 0.5 * 4.6, abs=0.1)


def test_a_runner_that_hits_the_ego_stops_and_does_not_push_through():
    env = _env()
    env.reset(seed=0)
    world = env.world
    ego = world.ego
    # A background car aimed at the standing ego from 20 m behind it, blind to it.
    lane, s = world.ego_lane().lane, world.ego_lane().s
    v = world.traffic.new_vehicle(lane, s - 20.0, speed=8.0, desired_speed=8.0)
    v.ignores_rules = True
    hit = False
    for _ in range(100):
        _, _, _, _, info = env.step(np.array([0.0, 0.0, 1.0], dtype=np.float32))
        hit |= any(e["type"] == "collisions_vehicle" for e in info["events"])
        assert _max_overlap(world) <= MAX_OVERLAP
    assert hit
    assert not v.ignores_rules  # back to a normal driver that sees the ego
    assert v.position[0] != ego.position[0] or v.position[1] != ego.position[1]


def _nearest_solid_angle(world) -> float | None:
    """Angle (ego frame, left +) to the nearest solid within 25 m, if any."""
    ego = world.ego
    ex, ey = float(ego.position[0]), float(ego.position[1])
    best, angle = 25.0, None
    solids = [*world.traffic.vehicles, *world.obstacles, *world.layout_near(ex, ey)]
    for o in solids:
        dx, dy = float(o.position[0]) - ex, float(o.position[1]) - ey
        d = math.hypot(dx, dy)
        a = (math.atan2(dy, dx) - ego.heading + math.pi) % (2 * math.pi) - math.pi
        if 3.0 < d < best and abs(a) < math.radians(70):
            best, angle = d, a
    return angle


def _drive_adversarially(steps: int, seed: int, density: float) -> int:
    """Random controls, and full throttle at the nearest solid (parked cars, queues, poles, S1
    obstacles), in dense traffic; asserts after every step that the ego overlaps no solid by
    more than 5 cm. Returns the number of contacts."""
    rng = np.random.default_rng(seed)
    env = gym.make("PCSGUrban-v0", suite="town05-long-like", vehicle_density=density).unwrapped
    done, contacts = 0, 0
    while done < steps:
        env.reset(seed=int(rng.integers(1 << 30)))
        world = env.world
        mode, hold = "random", 0
        action = np.zeros(3, dtype=np.float32)
        for _ in range(2500):
            if hold <= 0:
                mode = "attack" if rng.random() < 0.6 else "random"
                hold = int(rng.integers(10, 60))
                action = np.array(
                    [rng.uniform(-1, 1), rng.uniform(0, 1), rng.uniform(0, 0.3)], dtype=np.float32
                )
            hold -= 1
            if mode == "attack":
                angle = _nearest_solid_angle(world)
                steer = 0.0 if angle is None else float(np.clip(-angle * 2.0, -1.0, 1.0))
                action = np.array([steer, 1.0, 0.0], dtype=np.float32)
            _, _, term, trunc, _ = env.step(action)
            done += 1
            contacts += sum(not isinstance(o, Pedestrian) for o, _k, _t in world.ego_collisions)
            overlap = _max_overlap(world)
            assert overlap <= MAX_OVERLAP, f"step {done}: the ego is {overlap:.3f} m inside a solid"
            if term or trunc:
                break
    return contacts


def test_property_adversarial_driving_5k_steps_never_ends_a_step_inside_a_solid():
    # About 12 s in the default run; the world-fidelity issue's 20k-step bound is the slow test.
    assert _drive_adversarially(5_000, seed=1, density=8.0) > 25


@pytest.mark.slow
def test_property_adversarial_driving_20k_steps_never_ends_a_step_inside_a_solid():
    # About 45 s: the acceptance bound of the world-fidelity issue.
    assert _drive_adversarially(20_000, seed=1, density=8.0) > 100


@pytest.mark.slow
def test_property_adversarial_driving_50k_steps_in_denser_traffic():
    assert _drive_adversarially(50_000, seed=0, density=12.0) > 250


def test_a_vehicle_pointing_into_another_stays_while_the_one_ahead_drives_off():
    env = _env()
    env.reset(seed=0)
    world = env.world
    table = world.town.table
    lane = next(u for u in world.town.road_lanes() if table.length[u] > 120.0)
    front = world.traffic.new_vehicle(lane, 30.0, speed=0.0, desired_speed=6.0)
    behind = world.traffic.new_vehicle(lane, 26.0, speed=0.0, desired_speed=6.0)  # 0.5 m+ inside
    world.focus = (float(front.position[0]), float(front.position[1]))  # simulate them
    assert penetration(footprint(behind), footprint(front)).depth > 0
    start_behind = behind.s
    for _ in range(50):
        world.step((0.0, 0.0, 1.0))
        # The one behind never moves while they touch.
        touching = penetration(footprint(behind), footprint(front)).depth > 0
        assert behind.s == start_behind or not touching
    assert front.s > 32.0  # the one ahead drove out of the contact
