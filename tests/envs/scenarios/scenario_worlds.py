"""Tiny worlds for the scenario tests: a route through the tiny town's centre junction with
chosen scenarios, no background traffic, no pedestrians."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym

import pcsg_bench  # noqa: F401  (registers the env)
from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.routes import RouteSpec, build_route
from pcsg_bench.envs.road.towns import register_town
from pcsg_bench.envs.suites import RouteSuite, register_suite
from pcsg_bench.envs.suites.suite import Background
from tests.conftest import center_junction, tiny_town

# In the one-lane tiny towns, lane 20 is the straight approach of the centre junction's south
# arm: it runs north along x = 101.75 from y = 9.5 (s = 0) to the stop line at y = 90.5 (s = 81).
APPROACH_LANE = 20
QUIET = Background(vehicle_density=0.0, pedestrian_density=0.0)


def approach_lane(town) -> int:
    """The centre junction's south approach lane next to the centre line."""
    return center_junction(town).arms["S"].in_lanes[0]


def approach_spec(town, turns: str = "S", s0: float = 5.0, end_s: float = 60.0) -> RouteSpec:
    """A route from ``s0`` on the centre junction's south approach, ``turns`` there and on."""
    info = town.lane_info[approach_lane(town)]
    return RouteSpec(
        route_id=f"scenario-test-{town.name}-{turns}",
        town=town.name,
        start=(info.road, info.direction, info.lane_pos, s0),
        turns=turns,
        end_s=end_s,
    )


def approach_route(town, turns: str = "S", **kw):
    """The built route of :func:`approach_spec`."""
    register_town(town.spec)
    return build_route(town, approach_spec(town, turns, **kw))


def scenario_env(
    scenarios: list[dict],
    turns: str = "S",
    control: str = "signal",
    two_lane: bool = False,
    sensors: str | None = None,
    seed: int = 0,
    **env_kwargs,
):
    """An unwrapped env on the approach route with ``scenarios``, reset with ``seed``
    (``env_kwargs``: further ``PCSGUrban-v0`` arguments)."""
    town = tiny_town(control, two_lane=two_lane)
    register_town(town.spec)
    spec = replace(approach_spec(town, turns), scenarios=tuple(scenarios))
    register_suite(
        RouteSuite("scenario-tests", "scenario tests", (spec,), background=QUIET), overwrite=True
    )
    env = gym.make(
        "PCSGUrban-v0", suite="scenario-tests", route=0, sensors=sensors, **env_kwargs
    ).unwrapped
    env.reset(seed=seed)
    return env


def drive(env, agent=None, until=None, steps: int = 3000, on_step=None):
    """Step ``agent`` (default: a rule-blind route follower at 6 m/s) until ``until(env)``, the
    route's end or ``steps``; returns the events seen."""
    agent = agent or RouteFollower(6.0)
    agent.bind(env)
    obs = env._observation()
    events = []
    for _ in range(steps):
        obs, _r, term, trunc, info = env.step(agent.act(obs))
        events += info["events"]
        if on_step is not None:
            on_step(env)
        if term or trunc or (until is not None and until(env)):
            break
    return events


def collisions(events: list[dict]) -> list[dict]:
    """The collision events among ``events``."""
    return [e for e in events if e["type"].startswith("collisions")]
