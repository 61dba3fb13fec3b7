"""LB1.0's scenarios on any route, placed as TransFuser's Town05 evaluation placed them.

The recipe, step by step, with its sources (autonomousvision/transfuser, branch ``cvpr2021``):

1. **Candidate triggers** (``tools/generate_scenarios.py``): every trigger point of the town
   (:func:`~.trigger_points.trigger_points`) is copied shifted by -10, -5, +5, +10 m along the
   world x axis and along the y axis, and each of the 9 positions in 4 headings (+0°, 90°,
   180°, 270°); every copy is a candidate for each of ``Scenario1, 3, 4, 7, 8, 9, 10`` ("discard
   lane changing scenarios": 2, 5, 6).
2. **Matching** (``leaderboard/utils/route_parser.py``, ``match_world_location_to_route``): a
   candidate belongs to the route at the first route point within ``TRIGGER_THRESHOLD`` = 2 m and
   ``TRIGGER_ANGLE_THRESHOLD`` = 10° of it.
3. **Validity** (``get_scenario_type``): ``Scenario4`` only where the route's next junction is a
   left or right turn, ``Scenario8`` a left turn, ``Scenario9`` a right turn, ``Scenario7`` any
   junction ahead; ``Scenario1``, ``3`` and ``10`` everywhere.
4. **Triggers** (``check_trigger_position``): candidates within 2 m and 10° of an earlier one
   share its trigger; each trigger collects the valid scenarios of its candidates.
5. **Sampling** (``route_scenario.py``, ``_scenario_sampling``, ``RandomState(0)`` for every
   route): per trigger in order, one of its scenarios uniformly; one whose position is within 2 m
   of a scenario sampled before is redrawn from the rest, and dropped when none is left.
6. **Building** (``_build_scenario_instances``): scenarios that cannot be built (no room to
   spawn, no junction ahead) are skipped, each built after those before it (their props are
   there). LB1.0 builds in trigger order; here the sampled scenarios are built in route order,
   the order the route's definitions list them and the env builds them in (the two differ only
   where two scenarios' props would meet).

A trigger only fires when the ego's route point comes within 1.5 m of it (``ScenarioTriggerer``):
candidates matched within 2 m but never within 1.5 m of a route point are dropped, as they never
start in LB1.0 either.
"""

from __future__ import annotations

import math

import numpy as np

from pcsg_bench.envs.road.routes import Route
from pcsg_bench.envs.road.town import Town
from pcsg_bench.envs.scenarios.base import TRIGGER_DISTANCE, ScenarioSetupError
from pcsg_bench.envs.scenarios.registry import LB1_SCENARIOS, build_scenario, scenario_class
from pcsg_bench.envs.scenarios.trigger_points import trigger_points

__all__ = [
    "SAMPLING_SEED",
    "TRIGGER_ANGLE",
    "TRIGGER_THRESHOLD",
    "candidates",
    "lb1_scenarios",
    "match_candidates",
]

TRIGGER_THRESHOLD = 2.0  # [m] route_parser.py
TRIGGER_ANGLE = math.radians(10.0)  # route_parser.py TRIGGER_ANGLE_THRESHOLD
SHIFTS = (-10.0, -5.0, 5.0, 10.0)  # [m] generate_scenarios.py ``range(-10, 11, 5)`` without 0
HEADINGS = 4  # copies per position, 90° apart
SAMPLING_SEED = 0  # route_scenario.py ``_scenario_sampling(random_seed=0)``, every route
_CELL = 4.0  # [m] grid cell of the candidate index (>= 2 x TRIGGER_THRESHOLD)


def candidates(town: Town) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TransFuser's copies of the town's trigger points: x, y, yaw (n,), in the file's order
    (per point: the point, then +-x and +-y shifts, each in four headings)."""
    pts = trigger_points(town)
    offsets = [(0.0, 0.0)]
    for d in SHIFTS:
        offsets += [(d, 0.0), (0.0, d)]
    dx = np.repeat(np.array([o[0] for o in offsets]), HEADINGS)
    dy = np.repeat(np.array([o[1] for o in offsets]), HEADINGS)
    dh = np.tile(np.arange(HEADINGS) * (math.pi / 2), len(offsets))
    x = (pts.x[:, None] + dx[None, :]).ravel()
    y = (pts.y[:, None] + dy[None, :]).ravel()
    yaw = (pts.yaw[:, None] + dh[None, :]).ravel()
    return x, y, yaw


def match_candidates(
    route: Route, x: np.ndarray, y: np.ndarray, yaw: np.ndarray
) -> list[tuple[int, int]]:
    """``(candidate, route index)`` of the candidates that match the route (step 2), in order:
    the first route point within ``TRIGGER_THRESHOLD`` and ``TRIGGER_ANGLE`` of each."""
    dense, heading = route.dense, route.dense_heading
    # Candidates within reach of some route point, found through the route's grid cells.
    cells = set()
    for cx, cy in np.floor(dense / _CELL).astype(np.int64):
        for i in (-1, 0, 1):
            for j in (-1, 0, 1):
                cells.add((int(cx) + i, int(cy) + j))
    keys = np.floor(np.stack([x, y], axis=1) / _CELL).astype(np.int64)
    near = np.flatnonzero([(int(a), int(b)) in cells for a, b in keys])
    if len(near) == 0:
        return []
    d2 = (x[near, None] - dense[None, :, 0]) ** 2 + (y[near, None] - dense[None, :, 1]) ** 2
    dyaw = np.abs((yaw[near, None] - heading[None, :] + math.pi) % (2 * math.pi) - math.pi)
    ok = (d2 < TRIGGER_THRESHOLD**2) & (dyaw < TRIGGER_ANGLE)
    return [(int(near[row]), int(np.argmax(ok[row]))) for row in np.flatnonzero(ok.any(axis=1))]


def _fire_index(route: Route, x: float, y: float, start: int) -> int | None:
    """The first route point from ``start`` on within the trigger distance of ``(x, y)``."""
    seg = route.dense[start : start + 8]
    d2 = (seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2
    hit = np.flatnonzero(d2 < TRIGGER_DISTANCE**2)
    return start + int(hit[0]) if len(hit) else None


def _triggers(town: Town, route: Route) -> list[list[dict]]:
    """Each trigger's valid scenario definitions, in trigger order (steps 2-4)."""
    triggers: list[tuple[float, float, float]] = []  # (x, y, yaw) of the first candidate
    members: list[list[dict]] = []
    cx, cy, yaw = candidates(town)
    for k, index in match_candidates(route, cx, cy, yaw):
        x, y = round(float(cx[k]), 2), round(float(cy[k]), 2)  # as the definition keeps it
        fire = _fire_index(route, x, y, index)
        if fire is None:
            continue  # never within 1.5 m of a route point: it never starts
        at = math.floor(float(route.dense_s[fire]) * 100.0) / 100.0
        specs = []
        for name in LB1_SCENARIOS:
            subtype = scenario_class(name).subtype_at(route, at, name)
            if subtype != "none":
                specs.append({"name": name, "at": at, "trigger": [x, y]})
        tid = next(
            (
                t
                for t, (tx, ty, th) in enumerate(triggers)
                if math.hypot(tx - x, ty - y) < TRIGGER_THRESHOLD
                and abs((th - yaw[k] + math.pi) % (2 * math.pi) - math.pi) < TRIGGER_ANGLE
            ),
            None,
        )
        if tid is None:
            triggers.append((x, y, float(yaw[k])))
            members.append([])
            tid = len(triggers) - 1
        members[tid] += specs
    return members


def _sample(members: list[list[dict]]) -> list[dict]:
    """One scenario per trigger (step 5), in trigger order."""
    rng = np.random.default_rng(SAMPLING_SEED)
    sampled: list[dict] = []

    def taken(spec: dict) -> bool:
        x, y = spec["trigger"]
        return any(
            math.hypot(x - s["trigger"][0], y - s["trigger"][1]) < TRIGGER_THRESHOLD
            for s in sampled
        )

    for options in members:
        options = list(options)
        choice = options.pop(int(rng.integers(len(options)))) if options else None
        while choice is not None and taken(choice):
            choice = options.pop(int(rng.integers(len(options)))) if options else None
        if choice is not None:
            sampled.append(choice)
    return sampled


def lb1_scenarios(town: Town, route: Route) -> list[dict]:
    """LB1.0's scenario definitions for a route, as TransFuser's evaluation sampled them
    (steps 1-6 of the module's recipe), in route order.

    Deterministic: the town's trigger points are fixed by its seed and the sampling generator
    by :data:`SAMPLING_SEED`.
    """
    sampled = _sample(_triggers(town, route))
    built, placed = [], []
    for spec in sorted(sampled, key=lambda sc: sc["at"]):  # stable: trigger order among equals
        try:
            sc = build_scenario(spec, route, town, placed)
        except ScenarioSetupError:
            continue
        placed += sc.footprints()
        built.append(spec)
    return built
