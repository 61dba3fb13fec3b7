"""Leaderboard reports: comparison tables (markdown, CSV, terminal) and plots.

Every number is recomputed from the route records with :mod:`pcsg_bench.leaderboard.metrics`
(so a plain CARLA LB1.0 results.json can be compared too): per-seed globals, then mean ± N−1 std
over seeds, as in the paper's Table I; with one seed the std is undefined and shown as
:data:`UNDEFINED_STD` (empty in the CSV), not as 0. Rows are run labels
(:mod:`~pcsg_bench.leaderboard.labels`: agent plus checkpoint), so two checkpoints of one agent
rank as two rows; each row shows its routes × seeds, and rows of different route × seed runs
are refused unless ``allow_mixed`` (:mod:`~pcsg_bench.leaderboard.coverage`). Plots use matplotlib's object API on the Agg canvas
(headless; pyplot and its global backend are never touched).

Only results of one benchmark version are ranked together (``meta.benchmark_version``, see
:mod:`pcsg_bench.core.benchmark_version`): :func:`leaderboard_table` and :func:`make_report` raise a
ValueError listing every input and its version otherwise, since a score measured in another
simulated world is not comparable. Records whose scores contradict their infractions are
already rejected by :func:`~pcsg_bench.leaderboard.results.load_results`.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcsg_bench.core.events import STATUS_CATEGORIES
from pcsg_bench.leaderboard.coverage import RunCoverage, check_same_runs
from pcsg_bench.leaderboard.metrics import (
    METRICS_VERSION,
    GlobalMetrics,
    MeanStd,
    aggregate_seeds,
    metrics_by_seed,
)
from pcsg_bench.leaderboard.metrics_lb2 import aggregate_lb2_seeds, lb2_metrics_by_seed
from pcsg_bench.leaderboard.records import RouteRecord
from pcsg_bench.leaderboard.results import RESULTS_FILENAME, ResultsDocument, load_results

# Re-exported: the route maps lived in this module before it was split (importers use either).
from pcsg_bench.leaderboard.route_maps import (  # noqa: F401
    INFRACTION_STYLE,
    agg_figure,
    plot_route_map,
    route_map_path,
)


@dataclass(frozen=True)
class Column:
    """One table column.

    Attributes:
        key: a :data:`~pcsg_bench.leaderboard.metrics.FLAT_METRIC_NAMES` metric name.
        header: column title.
        decimals: digits after the point in markdown / terminal tables.
        scale: factor applied before display (100 turns a fraction into a percentage).
    """

    key: str
    header: str
    decimals: int = 2
    scale: float = 1.0


PAPER_COLUMNS: tuple[Column, ...] = (
    Column("driving_score", "DS % ↑"),
    Column("route_completion", "RC % ↑"),
    Column("infraction_score", "IS ↑"),
    Column("collisions_pedestrian_per_km", "Coll. pedestrian /km ↓"),
    Column("collisions_vehicle_per_km", "Coll. vehicle /km ↓"),
    Column("collisions_layout_per_km", "Coll. static /km ↓"),
    Column("red_light_per_km", "Red light /km ↓"),
    Column("stop_infraction_per_km", "Stop sign /km ↓"),
)
"""The paper's Table I columns, in its order."""

EXTRA_COLUMNS: tuple[Column, ...] = (
    Column("offroad_pct", "Off-road % of km ↓"),
    Column("outside_route_lanes_per_km", "Off-road events /km ↓"),
    Column("route_dev_per_km", "Route dev. /km ↓"),
    Column("route_timeout_per_km", "Timeouts /km ↓"),
    Column("vehicle_blocked_per_km", "Blocked /km ↓"),
)
"""LB1.0 metrics the paper's table leaves out."""

STATUS_COLUMNS: tuple[Column, ...] = tuple(
    Column(f"status_{c}", f"{c.replace('_', ' ').capitalize()} %", decimals=1, scale=100.0)
    for c in STATUS_CATEGORIES
)
"""Share of routes per outcome [%]."""

ALL_COLUMNS: tuple[Column, ...] = PAPER_COLUMNS + EXTRA_COLUMNS + STATUS_COLUMNS

LB2_COLUMNS: tuple[Column, ...] = (
    Column("lb2_driving_score", "DS LB2.0 % ↑"),
    Column("lb2_infraction_score", "IS LB2.0 ↑", decimals=3),
    Column("lb2_success_rate", "Success % ↑", decimals=1),
    Column("lb2_efficiency", "Efficiency % ↑", decimals=1),
    Column("lb2_comfort", "Comfort % ↑", decimals=1),
    Column("lb2_min_speed_infractions_per_km", "Min speed /km ↓"),
    Column("lb2_scenario_timeouts_per_km", "Scenario timeouts /km ↓"),
)
"""Leaderboard 2.0's scores of the same runs (:mod:`~pcsg_bench.leaderboard.metrics_lb2`),
shown when every row has them (results written before they existed have not)."""


@dataclass(frozen=True)
class LeaderboardRow:
    """One label (an agent and its checkpoint) on one suite, aggregated over its seeds.

    Attributes:
        agent: agent name (``--agent`` of the evaluation).
        suite: route suite name.
        n_seeds: number of evaluation seeds.
        n_records: number of route × seed records.
        metrics: flat metric name → mean ± std over seeds.
        per_seed: the globals of each seed.
        benchmark_version: the benchmark version of the results (the same for every row).
        label: the leaderboard label (:mod:`~pcsg_bench.leaderboard.labels`); ``""`` = ``agent``.
        coverage: the route × seed runs of the row (:class:`RunCoverage`); None = not known.
    """

    agent: str
    suite: str
    n_seeds: int
    n_records: int
    metrics: Mapping[str, MeanStd]
    per_seed: Mapping[int, GlobalMetrics]
    benchmark_version: int = 1
    label: str = ""
    coverage: RunCoverage | None = None

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.agent)

    @property
    def n_routes(self) -> int:
        """Number of distinct routes (0 when the coverage is not known)."""
        return 0 if self.coverage is None else len(self.coverage.routes)

    @property
    def runs(self) -> str:
        """``routes × seeds`` (``"10 × 3"``; the run count added when some are missing)."""
        return self.coverage.text() if self.coverage is not None else f"? × {self.n_seeds}"


def _input_name(doc: ResultsDocument) -> str:
    return str(doc.path.parent if doc.path.name == RESULTS_FILENAME else doc.path)


def check_benchmark_versions(
    results: Sequence[ResultsDocument], names: Sequence[str | os.PathLike[str]] | None = None
) -> int:
    """The common benchmark version of ``results``; refuses to mix versions.

    Args:
        results: the loaded documents.
        names: how to name each document in the error (default: its folder, or the file when
            it is not called ``results.json``).

    Returns:
        The benchmark version shared by every document.

    Raises:
        ValueError: when ``results`` is empty, ``names`` has another length, or the documents
            have different versions (one line listing each input and its version, e.g.
            ``cannot rank results of different benchmark versions: runs/a (v1), runs/b (v2);
            re-evaluate the older runs``).
    """
    if not results:
        raise ValueError("no results documents to rank")
    if names is None:
        labels = [_input_name(d) for d in results]
    elif len(names) != len(results):
        raise ValueError(f"{len(names)} names for {len(results)} results documents")
    else:
        labels = [os.fspath(n) for n in names]
    versions = {d.benchmark_version for d in results}
    if len(versions) > 1:
        listed = ", ".join(
            f"{name} (v{d.benchmark_version})" for name, d in zip(labels, results, strict=True)
        )
        raise ValueError(
            f"cannot rank results of different benchmark versions: {listed}; "
            "re-evaluate the older runs"
        )
    return versions.pop()


def _group_by_label(
    results: Sequence[ResultsDocument],
) -> dict[tuple[str, str], list[ResultsDocument]]:
    """The documents per (label, suite), in input order.

    Raises:
        ValueError: a document without records, or a label shared by runs of different agents
            or checkpoints (their records would be merged into one row).
    """
    groups: dict[tuple[str, str], list[ResultsDocument]] = {}
    for doc in results:
        if not doc.records:
            raise ValueError(f"{doc.path}: no route records")
        group = groups.setdefault((doc.label, doc.suite), [])
        if group and _model(group[0]) != _model(doc):
            raise ValueError(
                f"label {doc.label!r} names different models: {_input_name(group[0])} "
                f"({_model_text(group[0])}) and {_input_name(doc)} ({_model_text(doc)}); "
                "evaluate them with different --label names"
            )
        group.append(doc)
    return groups


def _model(doc: ResultsDocument) -> tuple[str, str | None]:
    """What a row stands for: the agent and the content hash of its checkpoint."""
    return doc.agent, None if doc.checkpoint is None else doc.checkpoint.hash


def _model_text(doc: ResultsDocument) -> str:
    ckpt = "no checkpoint" if doc.checkpoint is None else f"checkpoint {doc.checkpoint.hash[:19]}"
    return f"agent {doc.agent!r}, {ckpt}"


def _row(label: str, suite: str, docs: Sequence[ResultsDocument], version: int) -> LeaderboardRow:
    """The row of one label on one suite (its documents' records merged).

    Raises:
        ValueError: the documents mix env ids, or a route × seed appears in two of them.
    """
    env_ids = {d.env_id for d in docs}
    if len(env_ids) > 1:
        raise ValueError(f"label {label!r} on {suite!r} was evaluated on env ids {sorted(env_ids)}")
    records: list[RouteRecord] = []
    seen: dict[tuple[str, int], Path] = {}
    for d in docs:
        for r in d.records:
            run = (r.route_id, r.seed)
            if run in seen:
                raise ValueError(
                    f"label {label!r}: route {r.route_id!r} seed {r.seed} is in both "
                    f"{seen[run]} and {d.path}"
                )
            seen[run] = d.path
            records.append(r)
    per_seed = metrics_by_seed(r.outcome() for r in records)
    metrics = aggregate_seeds(per_seed)
    lb2 = [r.lb2_outcome() for r in records]
    if all(o is not None for o in lb2):
        lb2_seeds = lb2_metrics_by_seed(o for o in lb2 if o is not None)
        metrics.update({f"lb2_{k}": v for k, v in aggregate_lb2_seeds(lb2_seeds).items()})
    return LeaderboardRow(
        agent=docs[0].agent,
        suite=suite,
        n_seeds=len(per_seed),
        n_records=len(records),
        metrics=metrics,
        per_seed=per_seed,
        benchmark_version=version,
        label=label,
        coverage=RunCoverage.of(
            label, [_input_name(d) for d in docs], [(suite, rid, seed) for rid, seed in seen]
        ),
    )


def leaderboard_table(
    results: Sequence[ResultsDocument], *, allow_mixed: bool = False
) -> list[LeaderboardRow]:
    """Rows comparing labels, sorted by mean driving score (best first, ties by label).

    One row per label and suite (:mod:`~pcsg_bench.leaderboard.labels`: the best and the last
    checkpoint of one agent are two rows); documents of one label and suite (e.g. seeds
    evaluated in separate runs) are merged. All documents must have the same benchmark version
    (:func:`check_benchmark_versions`), and every row the same route × seed runs
    (:func:`~pcsg_bench.leaderboard.coverage.check_same_runs`) unless ``allow_mixed``.

    Raises:
        ValueError: when ``results`` is empty, the documents have different benchmark versions,
            a label names two models (agent or checkpoint), a group mixes env ids, a route ×
            seed appears twice for one label, a document has no records, or (without
            ``allow_mixed``) the rows differ in routes or seeds.
    """
    if not results:
        raise ValueError("leaderboard_table needs at least one results document")
    version = check_benchmark_versions(results)
    groups = _group_by_label(results)
    rows = [_row(label, suite, docs, version) for (label, suite), docs in groups.items()]
    if not allow_mixed:
        check_same_runs([r.coverage for r in rows if r.coverage is not None])
    rows.sort(key=lambda r: (-r.metrics["driving_score"].mean, r.label))
    return rows


#: Shown for a standard deviation over fewer than two seeds (undefined, not zero).
UNDEFINED_STD = "—"


def format_cell(ms: MeanStd, col: Column) -> str:
    """``mean ± std`` of a metric as the tables print it (the std "—" for one sample)."""
    mean = f"{ms.mean * col.scale:.{col.decimals}f}"
    if ms.n < 2:
        return f"{mean} ± {UNDEFINED_STD}"
    return f"{mean} ± {ms.std * col.scale:.{col.decimals}f}"


def _grid(rows: Sequence[LeaderboardRow], columns: Sequence[Column]) -> list[list[str]]:
    with_suite = len({r.suite for r in rows}) > 1
    header = ["Agent", *(["Suite"] if with_suite else []), "Runs", *(c.header for c in columns)]
    body = [
        [
            r.label,
            *([r.suite] if with_suite else []),
            r.runs,
            *(format_cell(r.metrics[c.key], c) for c in columns),
        ]
        for r in rows
    ]
    return [header, *body]


def markdown_table(
    rows: Sequence[LeaderboardRow], columns: Sequence[Column] = PAPER_COLUMNS
) -> str:
    """A GitHub-markdown table, one row per agent, cells ``mean ± std`` over seeds."""
    grid = _grid(rows, columns)
    lines = ["| " + " | ".join(grid[0]) + " |", "|" + "|".join("---" for _ in grid[0]) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in grid[1:]]
    return "\n".join(lines) + "\n"


def format_table(rows: Sequence[LeaderboardRow], columns: Sequence[Column] = PAPER_COLUMNS) -> str:
    """A fixed-width text table for the terminal (what ``pcsg-bench evaluate`` prints)."""
    grid = _grid(rows, columns)
    widths = [max(len(row[i]) for row in grid) for i in range(len(grid[0]))]
    fmt = [
        row[0].ljust(widths[0])
        + "  "
        + "  ".join(cell.rjust(w) for cell, w in zip(row[1:], widths[1:], strict=True))
        for row in grid
    ]
    rule = "-" * len(fmt[0])
    return "\n".join([fmt[0], rule, *fmt[1:]]) + "\n"


def _csv_values(ms: MeanStd) -> list[str]:
    """Mean and std in full precision; the std empty when undefined (fewer than two seeds)."""
    return [repr(ms.mean), repr(ms.std) if ms.n >= 2 else ""]


def has_lb2(rows: Sequence[LeaderboardRow]) -> bool:
    """Whether every row has the :data:`LB2_COLUMNS` (all its records carry LB2.0 scores)."""
    return bool(rows) and all(c.key in r.metrics for r in rows for c in LB2_COLUMNS)


def csv_text(rows: Sequence[LeaderboardRow], columns: Sequence[Column] | None = None) -> str:
    """CSV with one row per label: label, agent, suite, runs (``routes × seeds``), n_routes,
    n_seeds, n_records, then ``<key>_mean``, ``<key>_std`` for every column (unscaled, full
    precision; the std empty for one seed). Default columns: :data:`ALL_COLUMNS`, and
    :data:`LB2_COLUMNS` when every row has them."""
    if columns is None:
        columns = ALL_COLUMNS + (LB2_COLUMNS if has_lb2(rows) else ())
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(
        ["label", "agent", "suite", "runs", "n_routes", "n_seeds", "n_records"]
        + [f"{c.key}_{part}" for c in columns for part in ("mean", "std")]
    )
    for r in rows:
        writer.writerow(
            [r.label, r.agent, r.suite, r.runs, r.n_routes, r.n_seeds, r.n_records]
            + [v for c in columns for v in _csv_values(r.metrics[c.key])]
        )
    return buf.getvalue()


def markdown_report(rows: Sequence[LeaderboardRow]) -> str:
    """The full ``leaderboard.md``: paper columns, further LB1.0 metrics, route outcomes."""
    suites = ", ".join(sorted({r.suite or "(unnamed)" for r in rows}))
    versions = ", ".join(f"v{v}" for v in sorted({r.benchmark_version for r in rows}))
    return "\n".join(
        [
            "# Leaderboard",
            "",
            f"Suite: {suites}. Benchmark version {versions}. "
            f"Metrics `{METRICS_VERSION}`: CARLA leaderboard 1.0 definitions; "
            "each cell is mean ± N−1 std over evaluation seeds of the per-seed global "
            f"({UNDEFINED_STD}: one seed, no std); Runs = routes × seeds. "
            "DS = mean of per-route RC × penalty; infractions per km are pooled over the driven "
            "km (RC/100 × dense route length).",
            "",
            "## Driving performance (the paper's Table I columns)",
            "",
            markdown_table(rows, PAPER_COLUMNS),
            "## Further infraction metrics",
            "",
            markdown_table(rows, EXTRA_COLUMNS),
            "## Route outcomes (share of routes)",
            "",
            markdown_table(rows, STATUS_COLUMNS),
            *_lb2_section(rows),
        ]
    )


def _lb2_section(rows: Sequence[LeaderboardRow]) -> list[str]:
    """The leaderboard-2.0 table of the same runs, when every row has its scores."""
    if not has_lb2(rows):
        return []
    return [
        "## Leaderboard 2.0 scores of the same runs",
        "",
        "LB1.0's penalties plus LB2.0's: 0.7 per scenario timeout, 1 − 0.3 × (1 − p/100) per "
        "route quarter driven at p < 100 % of the surrounding traffic's speed. Success = "
        "route completed with no infraction but min-speed ones (Bench2Drive's success rate). "
        "Efficiency = the ego's mean speed in % of the surrounding traffic's (Bench2Drive's 20 "
        "checkpoints per route); Comfort = the share of 2 s stretches inside nuPlan's comfort "
        "bounds (Bench2Drive's smoothness).",
        "",
        markdown_table(rows, LB2_COLUMNS),
    ]


def plot_scores(rows: Sequence[LeaderboardRow], out_png: str | os.PathLike[str]) -> Path:
    """Bars of DS, RC and IS per agent with ±std error bars over seeds."""
    fig = agg_figure(max(7.0, 4.0 + 1.5 * len(rows)), 3.6)
    axes = fig.subplots(1, 3)
    names = [r.label for r in rows]
    x = np.arange(len(rows))
    for ax, (key, title) in zip(
        axes,
        (
            ("driving_score", "Driving score [%]"),
            ("route_completion", "Route completion [%]"),
            ("infraction_score", "Infraction score"),
        ),
        strict=True,
    ):
        means = [r.metrics[key].mean for r in rows]
        stds = [r.metrics[key].std for r in rows]
        ax.bar(x, means, yerr=stds, capsize=4, color="#4c72b0")
        ax.set_xticks(x, names, rotation=30, ha="right")
        ax.set_title(title)
        ax.set_ylim(0, 100 if key != "infraction_score" else 1)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def plot_infractions(rows: Sequence[LeaderboardRow], out_png: str | os.PathLike[str]) -> Path:
    """Grouped bars of the paper's per-km infractions per agent with ±std error bars."""
    cols = PAPER_COLUMNS[3:]
    fig = agg_figure(max(8.0, len(cols) * (0.8 + 0.3 * len(rows))), 4.0)
    ax = fig.subplots()
    x = np.arange(len(cols))
    width = 0.8 / len(rows)
    for i, r in enumerate(rows):
        means = [r.metrics[c.key].mean for c in cols]
        stds = [r.metrics[c.key].std for c in cols]
        ax.bar(
            x + (i - (len(rows) - 1) / 2) * width, means, width, yerr=stds, capsize=3, label=r.label
        )
    ax.set_xticks(x, [c.header.replace(" ↓", "") for c in cols], rotation=20, ha="right")
    ax.set_ylabel("infractions per km")
    ax.legend()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`make_report` wrote, and the rows it computed."""

    markdown: Path
    csv: Path
    scores_png: Path
    infractions_png: Path
    rows: tuple[LeaderboardRow, ...]


def make_report(
    result_dirs: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    *,
    route_map_fn: Callable[[RouteRecord, str], None] | None = None,
    allow_mixed: bool = False,
) -> ReportFiles:
    """Write ``leaderboard.md``, ``leaderboard.csv``, ``scores.png`` and ``infractions.png``.

    Args:
        result_dirs: folders holding a ``results.json`` (or the files themselves), one or more
            per agent.
        out_dir: folder for the report (created).
        route_map_fn: called once per route record with the record and its document's
            label, e.g. to draw its map with :func:`plot_route_map` and the town image (the
            report does not know the towns) at :func:`route_map_path`.
        allow_mixed: rank rows of different routes or seeds side by side (see
            :func:`leaderboard_table`).

    Raises:
        FileNotFoundError / ValueError: from :func:`load_results` and :func:`leaderboard_table`;
            a ValueError naming each of ``result_dirs`` and its version when their benchmark
            versions differ.
    """
    result_dirs = list(result_dirs)
    docs = [load_results(p) for p in result_dirs]
    if docs:
        check_benchmark_versions(docs, result_dirs)
    rows = leaderboard_table(docs, allow_mixed=allow_mixed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "leaderboard.md"
    md.write_text(markdown_report(rows), encoding="utf-8")
    csv_path = out / "leaderboard.csv"
    csv_path.write_text(csv_text(rows), encoding="utf-8")
    scores_png = plot_scores(rows, out / "scores.png")
    infractions_png = plot_infractions(rows, out / "infractions.png")
    if route_map_fn is not None:
        for doc in docs:
            for record in doc.records:
                route_map_fn(record, doc.label)
    return ReportFiles(md, csv_path, scores_png, infractions_png, tuple(rows))
