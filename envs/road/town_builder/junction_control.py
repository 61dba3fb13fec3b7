"""Junction control: which control each junction gets, its major road and signal plan, and where
its connectors conflict with each other and cross the crosswalks.

Controls are drawn with the spec's ``control_weights`` (optionally guaranteeing every kind); the
major road is the through pair of arms of a T-junction, else the pair with more lanes (a random
one on a tie). A signalised junction gets two phases (the major road's and the minor road's, in
random order) with green durations drawn in ``[green_min, green_max]``.
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.road.lanes import LaneTable
from pcsg_bench.envs.road.town_builder.plane import points_in_quad
from pcsg_bench.envs.road.town_model import Conflict, Crosswalk, Junction, LaneInfo
from pcsg_bench.envs.road.town_spec import CONTROL_KINDS, TownSpec

__all__ = [
    "CONFLICT_DISTANCE",
    "CROSSING_MARGIN",
    "assign_control",
    "draw_controls",
    "find_conflicts",
]

CONFLICT_DISTANCE = 2.8  # [m] centre-line distance under which two connectors conflict
CROSSING_MARGIN = 1.0  # [m] a connector crosses a crosswalk where it passes this close to it


def draw_controls(spec: TownSpec, n_junctions: int, rng: np.random.Generator) -> list[str]:
    """The control kind of each junction (``spec.control_weights``, every kind if required)."""
    weights = np.asarray(spec.control_weights, dtype=float)
    weights /= weights.sum()
    controls = [
        CONTROL_KINDS[k] for k in rng.choice(len(CONTROL_KINDS), size=n_junctions, p=weights)
    ]
    if spec.require_all_controls:
        missing = [c for c in CONTROL_KINDS if c not in controls]
        order = rng.permutation(n_junctions)
        # A missing control goes to a junction whose control occurs elsewhere too: taking
        # a town's only junction of a kind would lose that kind. With the same draw, towns
        # that had every control this way before are unchanged.
        for k in order:
            if not missing:
                break
            if controls.count(controls[k]) > 1:
                controls[k] = missing.pop(0)
    return controls


def assign_control(j: Junction, spec: TownSpec, rng: np.random.Generator) -> None:
    """Mark the major road's arms and, when signalised, draw the phase plan."""
    names = list(j.arms)
    pairs = [p for p in (("E", "W"), ("N", "S")) if p[0] in j.arms and p[1] in j.arms]
    if len(names) == 3:
        through = pairs[0]
    else:
        lanes = {p: j.arms[p[0]].n_lanes for p in pairs}
        best = max(lanes.values())
        top = [p for p in pairs if lanes[p] == best]
        through = top[int(rng.integers(len(top)))]
    for name in through:
        j.arms[name].major = True
    if j.control == "signal":
        minor = tuple(a for a in names if a not in through)
        j.phases = [tuple(through), minor] if rng.random() < 0.5 else [minor, tuple(through)]
        j.green = [float(rng.uniform(spec.green_min, spec.green_max)) for _ in j.phases]


def find_conflicts(
    junctions: list[Junction], info: list[LaneInfo], table: LaneTable, crosswalks: list[Crosswalk]
) -> None:
    """Fill every junction's ``conflicts`` and ``crossings`` from its connectors' centre lines."""
    for j in junctions:
        polys = {c: table.polyline(c) for c in j.connectors}
        svals = {c: np.linspace(0.0, table.length[c], len(polys[c])) for c in j.connectors}
        _connector_conflicts(j, info, polys, svals)
        _crosswalk_crossings(j, crosswalks, polys, svals)


def _connector_conflicts(
    j: Junction, info: list[LaneInfo], polys: dict[int, np.ndarray], svals: dict[int, np.ndarray]
) -> None:
    """Conflict zones of every pair of connectors coming closer than ``CONFLICT_DISTANCE``."""
    for c in j.connectors:
        j.conflicts[c] = []
    cons = j.connectors
    for ia, ca in enumerate(cons):
        for cb in cons[ia + 1 :]:
            A, B = polys[ca], polys[cb]
            d = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
            close = d < CONFLICT_DISTANCE
            if not close.any():
                continue
            ia_idx = np.flatnonzero(close.any(axis=1))
            ib_idx = np.flatnonzero(close.any(axis=0))
            same_src = info[ca].predecessors == info[cb].predecessors
            same_dst = info[ca].successors == info[cb].successors
            kind = "diverge" if same_src else "merge" if same_dst else "cross"
            sa0, sa1 = float(svals[ca][ia_idx[0]]), float(svals[ca][ia_idx[-1]])
            sb0, sb1 = float(svals[cb][ib_idx[0]]), float(svals[cb][ib_idx[-1]])
            j.conflicts[ca].append(Conflict(cb, sa0, sa1, sb0, sb1, kind))
            j.conflicts[cb].append(Conflict(ca, sb0, sb1, sa0, sa1, kind))


def _crosswalk_crossings(
    j: Junction,
    crosswalks: list[Crosswalk],
    polys: dict[int, np.ndarray],
    svals: dict[int, np.ndarray],
) -> None:
    """Where each connector of a junction passes over the junction's crosswalks."""
    for c in j.connectors:
        j.crossings[c] = []
        P = polys[c]
        for arm in j.arms.values():
            cw = crosswalks[arm.crosswalk]
            inside = points_in_quad(P, cw.polygon, margin=CROSSING_MARGIN)
            if inside.any():
                idx = np.flatnonzero(inside)
                j.crossings[c].append((cw.id, float(svals[c][idx[0]]), float(svals[c][idx[-1]])))
