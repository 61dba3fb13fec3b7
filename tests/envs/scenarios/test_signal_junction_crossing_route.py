"""SignalJunctionCrossingRoute (LB1.0 Scenario7/8/9): the light sequence on the ego's junction,
its states and durations, and no scripted actor."""

import math

import pytest

from pcsg_bench.agents.route_follower import RouteFollower
from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW
from pcsg_bench.envs.scenarios import ScenarioSetupError, build_scenario
from pcsg_bench.envs.scenarios.signal_junction_crossing_route import (
    DIST_TO_WAITING_TIME,
    RED_TIME,
    TRIGGER_DISTANCE,
    YELLOW_TIME,
    annotate,
)
from tests.conftest import center_junction, tiny_town
from tests.envs.scenarios.scenario_worlds import approach_route, drive, scenario_env


def test_subtypes_follow_the_route_movement():
    town = tiny_town("signal")
    for turns, name, subtype in (
        ("S", "Scenario7", "S7opposite"),
        ("L", "Scenario7", "S7left"),
        ("R", "Scenario7", "S7right"),
        ("L", "Scenario8", "S8left"),
        ("R", "Scenario9", "S9right"),
    ):
        route = approach_route(town, turns)
        assert build_scenario({"name": name, "at": 2.0}, route, town).subtype() == subtype
    for turns, name in (("S", "Scenario8"), ("R", "Scenario8"), ("S", "Scenario9")):
        with pytest.raises(ScenarioSetupError):
            build_scenario({"name": name, "at": 2.0}, approach_route(town, turns), town)


def test_annotations_name_the_approaches_relative_to_the_ego():
    arms = ("E", "N", "W", "S")
    # From the south (heading north): traffic from the east comes from the right.
    assert annotate("S", arms) == {"ref": "S", "right": "E", "opposite": "N", "left": "W"}
    assert annotate("E", ("E", "N", "S")) == {"ref": "E", "right": "N", "left": "S"}


def _sequence(env, sc):
    """(time, ego distance to its junction entry, states of every arm) each step after the
    trigger, and whether the junction was given back."""
    j = center_junction(env.world.town)
    log = []

    def record(env):
        if sc.triggered and sc.junction is not None:
            sig = env.world.signals
            states = {arm: sig.state(j.id, arm, env.world.time) for arm in j.arms}
            log.append((env.world.time, sc._distance_to_entry(), states, sig.overridden(j.id)))

    drive(env, RouteFollower(3.0), until=lambda e: sc.done, on_step=record, steps=1500)
    return log


def _runs(log, arm):
    """(state, start time, end time) runs of one arm's state while overridden."""
    runs = []
    for t, _d, states, held in log:
        if not held:
            continue
        if runs and runs[-1][0] == states[arm]:
            runs[-1][2] = t
        else:
            runs.append([states[arm], t, t])
    return runs


def test_the_light_sequence_yellow_2_s_red_then_green_with_the_crossing_approach_green():
    env = scenario_env([{"name": "Scenario7", "at": 5.0}])
    sc = env.world.scenarios.scenarios[0]
    log = _sequence(env, sc)
    assert sc.done and sc.configuration == "right"  # S7opposite opens the right first
    dt = env.world.dt
    ego = [r[:2] for r in _runs(log, "S")]
    assert [state for state, _t in ego] == [GREEN, YELLOW, RED, GREEN]
    first = log[0][2]
    assert first == {"S": GREEN, "E": RED, "N": RED, "W": RED}  # at the trigger: the ego's green
    # Scenarios update at the start of a step (from the pose the previous step ended in).
    yellow = next(k for k, row in enumerate(log) if row[2]["S"] == YELLOW)
    assert log[yellow - 1][1] < TRIGGER_DISTANCE <= log[yellow - 2][1]  # 10 m from the entry
    runs = _runs(log, "S")
    assert runs[1][2] - runs[1][1] + dt == pytest.approx(YELLOW_TIME, abs=dt + 1e-9)
    j = center_junction(env.world.town)
    gap = math.dist(j.arms["S"].stop_line.mean(axis=0), j.arms["E"].stop_line.mean(axis=0))
    red = runs[2][2] - runs[2][1] + dt
    assert red == pytest.approx(RED_TIME + DIST_TO_WAITING_TIME * gap, abs=dt + 1e-9)
    red_rows = [row[2] for row in log if row[3] and row[2]["S"] == RED]
    assert all(s["E"] == GREEN and s["N"] == RED and s["W"] == RED for s in red_rows)
    green_rows = [row[2] for row in log if row[3] and row[2]["S"] == GREEN][len(red_rows) :]
    assert green_rows and all(s["E"] == GREEN for s in green_rows[-3:])  # both green
    assert not log[-1][3]  # given back once the ego left the junction
    assert not env.world.traffic.vehicles and not env.world.pedestrians.peds  # nothing scripted


def test_the_cycle_resumes_where_it_was_frozen():
    env = scenario_env([{"name": "Scenario9", "at": 5.0}], turns="R")
    sc = env.world.scenarios.scenarios[0]
    sig = env.world.signals
    j = center_junction(env.world.town).id
    before = None
    for _ in range(400):
        env.step([0.0, 0.0, 0.0] if sc.triggered else [0.0, 0.5, 0.0])
        if sc.triggered and before is None:
            before = sig._frozen_at[j]
        if sc.triggered and sc.junction is not None:
            break
    assert sc.configuration == "left"  # S9right opens the left first
    sig.release(j, env.world.time)
    assert (env.world.time + sig.offset[j]) % env.world.town.junctions[j].cycle == pytest.approx(
        before
    )


def test_nothing_happens_at_a_junction_without_lights():
    env = scenario_env([{"name": "Scenario7", "at": 5.0}], control="all_way_stop")
    sc = env.world.scenarios.scenarios[0]
    drive(env, RouteFollower(3.0), until=lambda e: sc.done, steps=600)
    assert sc.done and sc.junction is None
