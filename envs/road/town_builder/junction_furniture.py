"""Junction furniture: stop lines, crosswalks, stop signs and traffic-signal heads on every arm.

Each arm gets a stop line across its incoming lanes and a crosswalk across the whole carriageway
(parking strips included). Stop-controlled approaches (every arm of an all-way stop, the minor
arms of a two-way stop) get a stop-sign post beside the stop line; signalised junctions get one
far-side mast arm per approach (US style): the head hangs over the approach lanes beyond the
junction, visible from the stop line.
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.road.town_builder.plane import add, left_of, right_of
from pcsg_bench.envs.road.town_model import (
    ARM_DIRECTIONS,
    CROSSWALK_WIDTH,
    OPPOSITE,
    Arm,
    Crosswalk,
    Junction,
)
from pcsg_bench.envs.road.town_spec import TownSpec

__all__ = [
    "SIGNAL_FAR_SIDE_GAP",
    "SIGNAL_HEAD_HEIGHT",
    "SIGNAL_POLE_CURB_OFFSET",
    "STOP_SIGN_CURB_OFFSET",
    "STOP_SIGN_SETBACK",
    "place_furniture",
]

STOP_SIGN_SETBACK = 0.8  # [m] stop-sign post behind its stop line (away from the junction)
STOP_SIGN_CURB_OFFSET = 0.8  # [m] stop-sign post outside the curb
SIGNAL_FAR_SIDE_GAP = 1.0  # [m] signal mast beyond the far crosswalk's outer edge
SIGNAL_HEAD_HEIGHT = 5.2  # [m] centre of a signal head above the ground
SIGNAL_POLE_CURB_OFFSET = 0.8  # [m] signal pole outside the far side's curb


def place_furniture(spec: TownSpec, junctions: list[Junction]) -> list[Crosswalk]:
    """Stop lines, crosswalks, stop signs and signal heads of every junction arm.

    Sets each arm's ``stop_line``, ``crosswalk``, ``stop_sign``, ``signal_head`` and
    ``signal_pole``.

    Returns:
        The crosswalks by id.
    """
    crosswalks: list[Crosswalk] = []
    for j in junctions:
        for name, arm in j.arms.items():
            u = ARM_DIRECTIONS[name]
            r_in = right_of((-u[0], -u[1]))  # side of the incoming lanes
            p_stop = add(j.center, u, j.r_stop)
            arm.stop_line = np.array([p_stop, add(p_stop, r_in, arm.n_lanes * spec.lane_width)])
            cw = _crosswalk(spec, j, name, arm, len(crosswalks))
            crosswalks.append(cw)
            arm.crosswalk = cw.id
            stop_here = j.control == "all_way_stop" or (
                j.control == "two_way_stop" and not arm.major
            )
            if stop_here:
                post = add(
                    add(j.center, u, j.r_stop + STOP_SIGN_SETBACK),
                    r_in,
                    arm.curb + STOP_SIGN_CURB_OFFSET,
                )
                arm.stop_sign = (float(post[0]), float(post[1]))
            if j.control == "signal":
                _mount_signal(spec, j, name, arm)
    return crosswalks


def _crosswalk(spec: TownSpec, j: Junction, name: str, arm: Arm, cid: int) -> Crosswalk:
    """The crosswalk across arm ``name``: its carriageway polygon and its two sidewalk ends."""
    u = ARM_DIRECTIONS[name]
    c0 = add(j.center, u, j.r_crosswalk)
    c1 = add(j.center, u, j.r_crosswalk + CROSSWALK_WIDTH)
    lat = left_of(u)
    poly = np.array(
        [
            add(c0, lat, -arm.curb),
            add(c1, lat, -arm.curb),
            add(c1, lat, arm.curb),
            add(c0, lat, arm.curb),
        ]
    )
    mid = add(j.center, u, j.r_crosswalk + CROSSWALK_WIDTH / 2)
    side = arm.curb + spec.sidewalk_width / 2
    ends = np.array([add(mid, lat, -side), add(mid, lat, side)])  # R side, L side
    return Crosswalk(
        id=cid, junction=j.id, arm=name, polygon=poly, ends=ends, length=float(2 * side)
    )


def _mount_signal(spec: TownSpec, j: Junction, name: str, arm: Arm) -> None:
    """The far-side signal head and pole governing the approach through arm ``name``."""
    u = ARM_DIRECTIONS[name]
    r_in = right_of((-u[0], -u[1]))
    far = add(j.center, u, -(j.r_crosswalk + CROSSWALK_WIDTH + SIGNAL_FAR_SIDE_GAP))
    head = add(far, r_in, arm.n_lanes * spec.lane_width / 2)
    opp = j.arms.get(OPPOSITE[name])
    pole_off = (opp.curb if opp else max(j.half_x, j.half_y)) + SIGNAL_POLE_CURB_OFFSET
    pole = add(far, r_in, pole_off)
    arm.signal_head = (float(head[0]), float(head[1]), SIGNAL_HEAD_HEIGHT)
    arm.signal_pole = (float(pole[0]), float(pole[1]))
