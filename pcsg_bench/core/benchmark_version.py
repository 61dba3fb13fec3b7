"""The benchmark version: which simulated world, criteria and suites produced a score.

Scores are only comparable when they come from the same benchmark. :data:`BENCHMARK_VERSION` is
written into every ``results.json`` (``meta.benchmark_version``); the leaderboard refuses to rank
results of different versions side by side and ``pcsg-bench evaluate --resume`` refuses to
extend a results file of another version. A file without the field is version 1.

Bump it (and add a ``CHANGELOG.md`` entry) for any change to the simulated world, the criteria,
the route suites or the scenarios that changes the scores an agent gets: actor behaviour, physics
or contacts, infraction detection, route geometry, the expert's driving. Changes to how scores
are computed from the records are versioned separately by
:data:`pcsg_bench.leaderboard.metrics.METRICS_VERSION`; the env id ``PCSGUrban-v0`` stays, it
is the public name.

History (details in ``CHANGELOG.md``):
    1. The initial release (pcsg-bench 0.1.0).
    2. World fidelity: solid contacts, full-width red-light / stop checks, off-road measured
       along route progress, a fair expert, no permanent jams, scores recomputed on load.
    3. The town05 and training suites as leaderboard 1.0 ran TransFuser's routes: LB1.0's
       scenario classes (ControlLoss, DynamicObjectCrossing, VehicleTurningRoute,
       SignalJunctionCrossingRoute, NoSignalJunctionCrossingRoute) placed by its recipe, its
       background (no pedestrians, Town05's 120 vehicles as a density); the expert slows before
       junctions and holds a stop through a light manipulation's flicker.

This module imports nothing, so both the leaderboard and the environment code may use it.
"""

from __future__ import annotations

__all__ = ["BENCHMARK_VERSION", "LEGACY_BENCHMARK_VERSION"]

BENCHMARK_VERSION = 3
"""The version of the benchmark this code runs; bump it whenever scores would change."""

LEGACY_BENCHMARK_VERSION = 1
"""The version of results that carry no ``meta.benchmark_version`` (written before it existed)."""
