"""Signal phase plans and pedestrian walk phases."""

import numpy as np
import pytest

from pcsg_bench.envs.road.signals import GREEN, RED, YELLOW, SignalController
from tests.conftest import center_junction, tiny_town


def test_phase_sequence_and_exclusive_greens():
    town = tiny_town("signal")
    j = center_junction(town)
    sig = SignalController(town, np.random.default_rng(0))
    dt = 0.1
    times = np.arange(0.0, 2 * j.cycle, dt)
    states = {a: np.array([sig.state(j.id, a, t) for t in times]) for a in j.arms}
    for s in states.values():
        # Green, then yellow, then red; never straight from green to red.
        changes = [(s[k - 1], s[k]) for k in range(1, len(s)) if s[k] != s[k - 1]]
        assert (GREEN, RED) not in changes and (RED, YELLOW) not in changes
        assert set(changes) <= {(GREEN, YELLOW), (YELLOW, RED), (RED, GREEN)}
        yellow_time = np.count_nonzero(s == YELLOW) * dt / 2
        assert abs(yellow_time - j.yellow) < 0.15
    # Crossing approaches are never both non-red.
    for ph0, ph1 in [(j.phases[0], j.phases[1])]:
        for a in ph0:
            for b in ph1:
                assert not np.any((states[a] != RED) & (states[b] != RED))
    # An all-red clearance separates the phases.
    any_go = np.zeros(len(times), bool)
    for s in states.values():
        any_go |= s != RED
    assert np.count_nonzero(~any_go) * dt / 2 >= 2 * j.all_red - 0.15


def test_walk_only_while_the_parallel_flow_is_green():
    town = tiny_town("signal")
    j = center_junction(town)
    sig = SignalController(town, np.random.default_rng(1))
    for name, arm in j.arms.items():
        cw = arm.crosswalk
        assert sig.is_signalised(cw)
        for t in np.arange(0.0, 2 * j.cycle, 0.1):
            if sig.walk(cw, t):
                # Vehicles on this crosswalk's own arm are stopped; the parallel flow has green.
                assert sig.state(j.id, name, t) == RED
                assert any(sig.state(j.id, other, t) == GREEN for other in j.arms if other != name)
    assert sig.time_to_change(j.id, next(iter(j.arms)), 0.0) > 0


def test_offsets_come_from_the_generator():
    town = tiny_town("signal")
    a = SignalController(town, np.random.default_rng(5))
    b = SignalController(town, np.random.default_rng(5))
    c = SignalController(town, np.random.default_rng(6))
    assert a.offset == b.offset and a.offset != c.offset


def test_a_scenario_override_holds_its_states_and_the_cycle_resumes_where_it_froze():
    town = tiny_town("signal")
    j = center_junction(town)
    sig = SignalController(town, np.random.default_rng(2))
    t0 = 12.3
    tau = (t0 + sig.offset[j.id]) % j.cycle
    key = sig.cycle_index(j.id, t0)
    version = sig.version
    sig.override(j.id, {"S": YELLOW, "E": GREEN}, t0)
    assert sig.overridden(j.id) and sig.version > version
    for t in (t0, t0 + 50.0, t0 + 500.0):  # whatever the time
        assert [sig.state(j.id, a, t) for a in ("S", "E", "N", "W")] == [YELLOW, GREEN, RED, RED]
    assert sig.time_to_change(j.id, "S", t0) == float("inf")
    assert sig.cycle_index(j.id, t0) != key  # a new yellow onset
    assert not any(sig.walk(j.arms[a].crosswalk, t0) for a in j.arms)
    sig.override(j.id, {"S": RED}, t0 + 5.0)  # a second change keeps the first freeze point
    t1 = t0 + 40.0
    sig.release(j.id, t1)
    assert not sig.overridden(j.id)
    assert (t1 + sig.offset[j.id]) % j.cycle == pytest.approx(tau)
    assert sig.cycle_index(j.id, t1) not in (key, sig.cycle_index(j.id, t0))


def test_only_signalised_junctions_can_be_overridden():
    town = tiny_town("all_way_stop")
    sig = SignalController(town, np.random.default_rng(0))
    with pytest.raises(ValueError, match="no signals"):
        sig.override(center_junction(town).id, {"S": GREEN}, 0.0)
