"""Tiny, exactly known scenes for the sensor tests (no traffic, no pedestrians)."""

from __future__ import annotations

import math

import numpy as np

from pcsg_bench.envs.actors.pedestrians import PedestrianConfig
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.road.frame import ego_to_world
from pcsg_bench.envs.world import World, WorldConfig
from tests.conftest import center_junction, tiny_town

# In every tiny town, lane 20 is the straight approach of the centre junction's south arm: it runs
# north along x = 101.75 from y = 9.5 (s = 0) to the stop line at y = 90.5 (s = 81).
APPROACH_LANE = 20
APPROACH_ARM = "S"


def quiet_world(control: str = "signal", ego_s: float = 20.0, seed: int = 0) -> World:
    """A tiny town without traffic or pedestrians, the ego on the south approach at ``ego_s``."""
    town = tiny_town(control)
    cfg = WorldConfig(
        traffic=TrafficConfig(vehicle_density=0.0), pedestrians=PedestrianConfig(density=0.0)
    )
    world = World(town, cfg, seed=seed)
    lane = town.lane_info[APPROACH_LANE]
    assert lane.ends_at == (center_junction(town).id, APPROACH_ARM), "tiny town layout changed"
    world.spawn_ego(APPROACH_LANE, ego_s)
    return world


def to_world(world: World, x: float, y: float) -> tuple[float, float]:
    """World position of an ego-frame point (x forward, y left, origin at the rear axle)."""
    ego = world.ego
    p = ego_to_world(np.array([x, y]), ego.rear_axle, ego.heading)
    return float(p[0]), float(p[1])


def add_box(
    world: World, x: float, y: float, length: float, width: float, height: float, label="box"
):
    """A static obstacle centred at ego-frame (x, y), aligned with the ego."""
    wx, wy = to_world(world, x, y)
    return world.add_obstacle(wx, wy, world.ego.heading, length, width, height, label)


def heading_deg(world: World) -> float:
    """The ego's heading [deg] (the approach runs north: 90)."""
    return math.degrees(world.ego.heading)
