"""Generate the literal route and scenario definitions of the town05 evaluation suites.

This documents how ``pcsg_bench/leaderboard/suites.py`` was produced; the suites themselves are
fixed data (a change here does not change the benchmark until the output is pasted there).

Usage: ``python scripts/generate_town05_suites.py > /tmp/suites.txt``
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.routes import RouteSpec, build_route
from pcsg_bench.envs.scenarios import runner_candidates, validate_scenario
from pcsg_bench.envs.towns import get_town

TOWN = "town05-like"
# Town05 Long: 10 routes, 531 ... 2101 m, 12.3 km in all.
LONG_TARGETS = [531, 780, 900, 1010, 1120, 1230, 1350, 1500, 1760, 2101]


def junction_info(town, route):
    out = []
    for k, ((j, _arm, conn), (i0, i1)) in enumerate(
        zip(route.junctions, route.junction_spans(), strict=True)
    ):
        out.append(
            (
                k,
                town.junctions[j].control,
                town.lane_info[conn].movement,
                float(route.dense_s[i0]),
                float(route.dense_s[i1]),
            )
        )
    return out


def road_stretches(town, route, min_len):
    """(start, end) route metres of road stretches at least 25 m from junctions."""
    info = town.lane_info
    kinds = np.array([info[u].kind == "road" for u in route.dense_lane])
    out, start = [], None
    for i, ok in enumerate(kinds):
        if ok and start is None:
            start = i
        if (not ok or i == len(kinds) - 1) and start is not None:
            a, b = route.dense_s[start] + 25.0, route.dense_s[i] - 25.0
            if b - a >= min_len:
                out.append((a, b, start, i))
            start = None
    return out


def scenarios_for(town, route, rng):
    info = town.lane_info
    specs, used = [], []

    def free(s):
        return all(abs(s - u) > 60.0 for u in used)

    for a, b, _i0, _i1 in road_stretches(town, route, 20.0):
        mid = 0.5 * (a + b)
        i = int(np.searchsorted(route.dense_s, mid))
        lane = int(route.dense_lane[i])
        li = info[lane]
        multi = li.left is not None or li.right is not None
        opt = route.dense_option[max(0, i - 30) : i + 30]
        if (
            multi
            and not any(o in (4, 5) for o in opt)
            and free(mid)
            and not any(s["type"] == "S1" for s in specs)
        ):
            specs.append({"type": "S1", "at": round(float(mid), 1)})
            used.append(mid)
        elif free(mid) and not any(s["type"] == "S3" for s in specs):
            specs.append({"type": "S3", "at": round(float(mid), 1)})
            used.append(mid)
    for k, control, move, s0, _s1 in junction_info(town, route):
        if not free(s0):
            continue
        runners = len([s for s in specs if s["type"] in ("S7", "S8", "S9")])
        if control == "signal":
            if runners >= 3:
                continue
            # The rarer red-light runners first (right turners can only cut in where the exit
            # has one lane), each type once per route, skipping types that cannot cross the
            # ego's movement at this junction.
            used_here = {s["type"] for s in specs}
            order = [t for t in ("S9", "S8", "S7") if t not in used_here] or ["S7"]
            feasible = [t for t in order if runner_candidates(town, route, k, t)]
            if not feasible:
                continue
            spec = {"type": feasible[0], "junction": k}
        elif move != "straight" and not any(s["type"] == "S4" for s in specs):
            spec = {"type": "S4", "junction": k}
        else:
            if len([s for s in specs if s["type"] == "S10"]) >= 2:
                continue
            spec = {"type": "S10", "junction": k}
        try:
            validate_scenario(spec, route, town)
        except ValueError:
            continue
        specs.append(spec)
        used.append(s0)
    return sorted(
        specs,
        key=lambda s: (
            s.get("at", 0.0) if "at" in s else junction_info(town, route)[s["junction"]][3]
        ),
    )


def search(town, target, tol, seeds, min_controls):
    best = None
    for seed in seeds:
        try:
            r = build_route(
                town,
                RouteSpec(
                    "x",
                    TOWN,
                    seed=seed,
                    min_length=target * (1 - tol),
                    max_length=target * (1 + tol),
                ),
            )
        except ValueError:
            continue
        if abs(r.length - target) > tol * target:
            continue
        controls = {town.junctions[j].control for j, _a, _c in r.junctions}
        score = (len(controls) >= min_controls, len(controls), len(r.junctions))
        if best is None or score > best[0]:
            best = (score, r)
    return best[1]


def main():
    town = get_town(TOWN)
    rng = np.random.default_rng(0)
    print("LONG = (")
    for n, target in enumerate(LONG_TARGETS):
        r = search(town, target, 0.06, range(1000 + 500 * n, 1500 + 500 * n), 4)
        sc = scenarios_for(town, r, rng)
        sp = r.spec
        print(
            f"    _route('town05-long-like/{n:02d}', {sp.start[0]}, {sp.start[1]}, {sp.start[2]}, {sp.start[3]:.1f}, '{sp.turns}', {sp.end_s:.1f}, {sc}),  # {r.length:.0f} m, {len(r.junctions)} junctions"
        )
    print(")")
    print("SHORT = (")
    for n in range(32):
        target = 100 + (n * 400) / 31
        r = search(town, target, 0.15, range(20000 + 300 * n, 20300 + 300 * n), 2)
        sc = scenarios_for(town, r, rng)[:2]
        sp = r.spec
        print(
            f"    _route('town05-short-like/{n:02d}', {sp.start[0]}, {sp.start[1]}, {sp.start[2]}, {sp.start[3]:.1f}, '{sp.turns}', {sp.end_s:.1f}, {sc}),  # {r.length:.0f} m"
        )
    print(")")


if __name__ == "__main__":
    main()
