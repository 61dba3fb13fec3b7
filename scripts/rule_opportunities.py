"""Count the traffic-rule encounters behind the red-light and stop-sign rates of evaluations.

Per-km infraction rates say little when a model drives a few hundred metres: a model that runs
every red light it meets can show a lower rate than one that meets more lights. This script reads
``results.json`` files (``pcsg-bench evaluate``), finds the junctions each route passes and how far
along the route each one starts (the route's geometry, built from its suite), and counts for every
run the signalised junctions and stop-controlled approaches the ego reached (``route_completion_m``
past the junction's entry), beside the red-light and stop-sign infractions it committed.

Usage::

    python scripts/rule_opportunities.py results/reproduce-cpu/models/pcsg/eval/results.json \
        results/reference/route_follower/town05-long-like/results.json
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.suites.registry import get_route
from pcsg_bench.leaderboard.results import load_results


@dataclass(frozen=True)
class Encounters:
    """Rule encounters and infractions summed over the runs of one results.json."""

    runs: int
    km: float
    signals_reached: int
    red_lights_run: int
    stops_reached: int
    stop_signs_run: int


def junction_entries(suite: str, route_id: str) -> list[tuple[float, str]]:
    """``(distance along the route [m], "signal" | "stop" | "other")`` of each junction passed."""
    route = get_route(suite, route_id)
    town = get_town(route.town)
    lanes = np.asarray(route.dense_lane)
    entries = []
    for junction_id, arm, connector in route.junctions:
        on_connector = np.flatnonzero(lanes == connector)
        if not len(on_connector):
            continue
        junction = town.junctions[junction_id]
        if junction.control == "signal":
            kind = "signal"
        elif junction.arms[arm].stop_controlled:
            kind = "stop"
        else:
            kind = "other"
        entries.append((float(route.dense_s[on_connector[0]]), kind))
    return entries


def count_encounters(results_path: str | Path) -> Encounters:
    """Sum the encounters and infractions over every run recorded in one results.json.

    Raises:
        FileNotFoundError, ValueError: from :func:`~pcsg_bench.leaderboard.results.load_results`.
    """
    records = load_results(results_path).records
    cache: dict[tuple[str, str], list[tuple[float, str]]] = {}
    signals = stops = 0
    for rec in records:
        key = (rec.suite, rec.route_id)
        if key not in cache:
            cache[key] = junction_entries(*key)
        reached = [kind for at, kind in cache[key] if at <= rec.route_completion_m]
        signals += reached.count("signal")
        stops += reached.count("stop")
    return Encounters(
        runs=len(records),
        km=sum(rec.route_completion_m for rec in records) / 1000.0,
        signals_reached=signals,
        red_lights_run=sum(len(rec.infractions.get("red_light", ())) for rec in records),
        stops_reached=stops,
        stop_signs_run=sum(len(rec.infractions.get("stop_infraction", ())) for rec in records),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", type=Path, help="results.json files or their folders")
    args = parser.parse_args()
    try:
        counted = [(path, count_encounters(path)) for path in args.results]
    except (FileNotFoundError, ValueError) as exc:
        parser.error(str(exc))
    print(
        "| results.json | runs | km | signalised junctions reached | red lights run "
        "| stop signs reached | stop signs run |"
    )
    print("|---|---|---|---|---|---|---|")
    for path, e in counted:
        print(
            f"| {path} | {e.runs} | {e.km:.2f} | {e.signals_reached} | {e.red_lights_run} "
            f"| {e.stops_reached} | {e.stop_signs_run} |"
        )


if __name__ == "__main__":
    main()
