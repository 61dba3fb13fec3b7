"""Shared fixtures: tiny towns and worlds for fast, exact tests."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pcsg_bench.envs.actors.pedestrians import PedestrianConfig
from pcsg_bench.envs.actors.traffic_config import TrafficConfig
from pcsg_bench.envs.road.town import TownSpec
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.world import World, WorldConfig
from tests.ray_cluster import ray_address  # noqa: F401  (the session's Ray cluster fixture)

CONTROL_ONLY = {
    "signal": (1, 0, 0, 0, 0),
    "all_way_stop": (0, 1, 0, 0, 0),
    "two_way_stop": (0, 0, 1, 0, 0),
    "priority": (0, 0, 0, 1, 0),
    "priority_right": (0, 0, 0, 0, 1),
}


def tiny_town(control: str = "signal", two_lane: bool = False, seed: int = 7):
    """A 3×3 grid: one four-way junction in the middle, four T-junctions on the ring."""
    spec = TownSpec(
        name=f"tiny-{control}-{int(two_lane)}-{seed}",
        seed=seed,
        columns=3,
        rows=3,
        block_min=100.0,
        block_max=100.0,
        two_lane_fraction=1.0 if two_lane else 0.0,
        removed_fraction=0.0,
        control_weights=CONTROL_ONLY[control],
        parking_fraction=0.0,
    )
    return get_town(spec)


def empty_world(town, seed: int = 0) -> World:
    """A world without background traffic or pedestrians; the ego parked off the road."""
    cfg = WorldConfig(
        traffic=TrafficConfig(vehicle_density=0.0), pedestrians=PedestrianConfig(density=0.0)
    )
    world = World(town, cfg, seed=seed)
    lane = town.road_lanes()[0]
    world.spawn_ego(lane, 5.0)
    x0, y0, _, _ = town.bounds
    world.ego.position[:] = (x0 + 5.0, y0 + 5.0)  # off the map: out of everyone's way
    world.ego_lane_hits = []
    world.focus = (0.5 * (town.bounds[0] + town.bounds[2]), 0.5 * (town.bounds[1] + town.bounds[3]))
    return world


def center_junction(town):
    """The four-way junction of a tiny town."""
    return next(j for j in town.junctions if len(j.arms) == 4)


@pytest.fixture
def signal_town():
    return tiny_town("signal")


def force_signal(world, junction: int, arm: str, state: int, hold: float) -> None:
    """Shift a junction's cycle so that ``arm`` shows ``state`` from t=now for >= ``hold`` s."""
    sig = world.signals
    cycle = world.town.junctions[junction].cycle
    t = world.time
    k = 0.0
    while k < cycle:
        sig.offset[junction] = k
        if sig.state(junction, arm, t) == state and sig.time_to_change(junction, arm, t) >= hold:
            return
        k += 0.1
    raise AssertionError(f"no offset gives state {state} for {hold} s")
