"""The actor protocols: every object of the world has the attributes the rest reads."""

import gymnasium as gym

import pcsg_bench  # noqa: F401
from pcsg_bench.envs.actors.base import (
    Actor,
    ActorKind,
    BackgroundVehicle,
    JunctionUser,
    RoadUser,
)


def test_every_world_object_implements_its_protocol():
    # Pedestrians on (the training suite's LB1.0 background has none).
    env = gym.make("PCSGUrban-v0", suite="training", pedestrian_density=12.0).unwrapped
    env.reset(seed=3)
    world = env.world
    ex, ey = world.ego.position
    world.add_obstacle(float(ex) + 40.0, float(ey), 0.0, 4.6, 1.9, 1.5, "broken_down_car")
    assert world.traffic.vehicles and world.pedestrians.peds and world.obstacles
    for actor in world.actors():
        assert isinstance(actor, RoadUser) and isinstance(actor, Actor)
    for solid in world.layout[:50]:
        assert isinstance(solid, Actor) and not isinstance(solid, RoadUser)
        assert solid.kind in (ActorKind.LAYOUT, ActorKind.OBSTACLE)
    junction_users = [world.ego, *world.traffic.vehicles]
    assert all(isinstance(u, JunctionUser) for u in junction_users)
    assert world.ego.kind == ActorKind.EGO and world.ego.actor_id == 0
    # The ego is outside the background traffic's reservation order.
    assert world.ego.stop_served_at is None and world.ego.junction_entry_time is None
    assert not any(isinstance(p, JunctionUser) for p in world.pedestrians.peds)
    assert all(isinstance(v, BackgroundVehicle) for v in world.traffic.vehicles)
    env.close()
