"""Signal phase plans and pedestrian walk phases."""

import numpy as np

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
