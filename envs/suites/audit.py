"""What a suite holds, for anyone to audit: every route's scenarios with their classes and
route metres, and the counts per class and per km (``pcsg-bench routes list --json``)."""

from __future__ import annotations

from collections import Counter

from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import build_scenario
from pcsg_bench.envs.suites.registry import get_route
from pcsg_bench.envs.suites.suite import RouteSuite

__all__ = ["route_audit", "suite_audit"]


def route_audit(suite: RouteSuite, route_id: str) -> dict:
    """One route: id, town, length, junctions and its scenarios as built (definition, class,
    subtype and what the class adds, e.g. a walker's speed), in route order."""
    route = get_route(suite, route_id)
    town = get_town(route.town)
    scenarios, placed = [], []
    for spec in route.scenarios:
        sc = build_scenario(spec, route, town, placed)
        placed += sc.footprints()
        scenarios.append({**sc.describe(), "route_m": round(sc.at, 2)})
    return {
        "route_id": route.route_id,
        "town": route.town,
        "length_m": round(route.length, 1),
        "junctions": len(route.junctions),
        "junction_controls": [town.junctions[j].control for j, _a, _c in route.junctions],
        "scenarios": scenarios,
    }


def _counts(routes: list[dict], key: str) -> dict[str, int]:
    return dict(sorted(Counter(sc[key] for r in routes for sc in r["scenarios"]).items()))


def suite_audit(suite: RouteSuite, limit: int | None = None) -> dict:
    """A suite: its background, routes (the first ``limit``) and scenario counts over them,
    per class, per name and per km."""
    ids = suite.route_ids if limit is None else suite.route_ids[:limit]
    routes = [route_audit(suite, rid) for rid in ids]
    km = sum(r["length_m"] for r in routes) / 1000.0
    by_class = _counts(routes, "class")
    return {
        "suite": suite.name,
        "description": suite.description,
        "background": suite.background.to_dict(),
        "routes_listed": len(routes),
        "routes": len(suite),
        "km": round(km, 3),
        "scenarios": sum(by_class.values()),
        "per_class": by_class,
        "per_name": _counts(routes, "name"),
        "per_km": {k: round(v / km, 2) for k, v in by_class.items()} if km else {},
        "route_list": routes,
    }
