"""Tables I–III of a reproduction in the paper's layout, beside the paper's numbers.

``tables.md`` prints each table twice: this benchmark's rows (mean ± std over the evaluation
seeds, the leaderboard's cells) and the paper's, with a plot of the driving score and route
completion of both (``table_I.png``, ``table_II.png``); ``tables.json`` holds the same numbers with,
for every row, the ``results.json`` / ``efficiency.json`` it comes from, so each cell can be
traced. A model whose evaluation is not finished has no row yet (it is listed as pending).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pcsg_bench.core.atomic import atomic_write_bytes, write_json_atomic
from pcsg_bench.reproduce.models import TABLES
from pcsg_bench.reproduce.paper import (
    PAPER_TABLE_I,
    PAPER_TABLE_II,
    PAPER_TABLE_III,
    PaperRow,
)
from pcsg_bench.reproduce.protocol import Protocol

__all__ = ["TABLES_JSON", "TABLES_MD", "plot_table", "write_tables"]

TABLES_MD = "tables.md"
TABLES_JSON = "tables.json"
_PAPER_ROWS = {"I": PAPER_TABLE_I, "II": PAPER_TABLE_II}
_CAPTIONS = {
    "I": "Table I: driving performance",
    "II": "Table II: ablations",
    "III": "Table III: efficiency",
}


def _finished_row(results: Path):
    """The leaderboard row of a finished evaluation, or None (missing or still running)."""
    from pcsg_bench.leaderboard.report import leaderboard_table
    from pcsg_bench.leaderboard.results import load_results

    if not results.is_file():
        return None
    doc = load_results(results)
    done, total = doc.progress
    if doc.entry_status == "Started" or done < total:
        return None
    return leaderboard_table([doc])[0]


def _metric_table(name: str, out: Path, protocol: Protocol) -> tuple[list[str], dict[str, Any]]:
    """Markdown lines and JSON of Table I or II."""
    from pcsg_bench.leaderboard.report import PAPER_COLUMNS, format_cell

    header = "| Model | Runs | " + " | ".join(c.header for c in PAPER_COLUMNS) + " |"
    rule = "|" + "---|" * (len(PAPER_COLUMNS) + 2)
    ours, paper, rows, pending = [header, rule], [header, rule], {}, []
    for model in TABLES[name]:
        results = out / "models" / model.name / "eval" / "results.json"
        row = _finished_row(results)
        paper_row: PaperRow = _PAPER_ROWS[name][model.name]
        paper.append(
            f"| {model.title} | 10 × 3 | "
            + " | ".join(f"{m:.2f} ± {s:.2f}" for m, s in paper_row.values)
            + " |"
        )
        if row is None:
            if protocol.models is None or model.name in protocol.models:
                pending.append(model.name)  # a model of the protocol's, not finished yet
            continue
        cells = [format_cell(row.metrics[c.key], c) for c in PAPER_COLUMNS]
        ours.append(f"| {model.title} | {row.runs} | " + " | ".join(cells) + " |")
        rows[model.name] = {
            "results": str(results.relative_to(out)),
            **{c.key: row.metrics[c.key].to_json() for c in PAPER_COLUMNS},
        }
    lines = [f"## {_CAPTIONS[name]}", "", f"This benchmark, `{protocol.eval_suite}`:", "", *ours]
    if pending:
        lines += ["", f"Not evaluated yet: {', '.join(pending)}."]
    if protocol.models is not None:
        lines += ["", f"The protocol trains only {', '.join(protocol.models)}."]
    if protocol.blocked_time is not None:
        lines += [
            "",
            f"Blocked timeout {protocol.blocked_time:g} s (the leaderboard's: 180 s): these "
            "scores are not comparable with CARLA's.",
        ]
    lines += ["", "The paper (CARLA Town05 Long):", "", *paper, ""]
    return lines, {"rows": rows, "pending": pending}


def _efficiency_table(out: Path) -> tuple[list[str], dict[str, Any]]:
    """Markdown lines and JSON of Table III."""
    header = "| Model | Parameters (M) | Training frames (K) | Training (min / epoch) | Inference (s / frame) |"
    rule = "|---|---|---|---|---|"
    ours, paper, rows, pending = [header, rule], [header, rule], {}, []
    for model in TABLES["III"]:
        p = PAPER_TABLE_III[model.name]
        paper.append(
            f"| {model.title} | {p.params_m:g} | {p.frames_k:g} | {p.minutes_per_epoch:g} | "
            f"{p.seconds_per_frame:g} |"
        )
        path = out / "models" / model.name / "efficiency.json"
        if not path.is_file():
            pending.append(model.name)
            continue
        e = json.loads(path.read_text(encoding="utf-8"))
        ours.append(
            f"| {model.title} | {e['params'] / 1e6:.2f} | {e['training_frames'] / 1e3:.1f} | "
            f"{e['minutes_per_epoch']:.2f} | {e['inference_s_per_frame']:.4f} |"
        )
        rows[model.name] = {"efficiency": str(path.relative_to(out)), **e}
    lines = [f"## {_CAPTIONS['III']}", "", "This benchmark (this machine):", "", *ours]
    if pending:
        lines += ["", f"Not measured yet: {', '.join(pending)}."]
    lines += ["", "The paper (one RTX 6000 GPU, 30 CPU cores):", "", *paper, ""]
    return lines, {"rows": rows, "pending": pending}


def plot_table(name: str, rows: dict[str, Any], out_png: Path) -> Path:
    """Driving score and route completion of a table's rows: this benchmark beside the paper."""
    import numpy as np

    from pcsg_bench.leaderboard.route_maps import agg_figure

    models = [m for m in TABLES[name] if m.name in rows]
    fig = agg_figure(max(7.0, 3.0 + 1.4 * len(models)), 3.8)
    x, width = np.arange(len(models)), 0.38
    for ax, (key, column, title) in zip(
        fig.subplots(1, 2),
        (
            ("driving_score", 0, "Driving score [%]"),
            ("route_completion", 1, "Route completion [%]"),
        ),
        strict=True,
    ):
        ours = [rows[m.name][key] for m in models]
        paper = [_PAPER_ROWS[name][m.name].values[column] for m in models]
        ax.bar(
            x - width / 2,
            [o["mean"] for o in ours],
            width,
            yerr=[o["std"] for o in ours],
            capsize=3,
            color="#4c72b0",
            label="this benchmark",
        )
        ax.bar(
            x + width / 2,
            [p[0] for p in paper],
            width,
            yerr=[p[1] for p in paper],
            capsize=3,
            color="#c0c0c0",
            label="paper (CARLA)",
        )
        ax.set_xticks(x, [m.title for m in models], rotation=30, ha="right")
        ax.set_title(title)
        ax.set_ylim(0, 118)  # room above 100 % for the legend
        ax.set_yticks(range(0, 101, 20))
    fig.axes[0].legend(loc="upper right", fontsize="small", ncol=2)
    fig.savefig(out_png)
    return out_png


def _run_lines(out: Path) -> list[str]:
    """The dataset and the machine of the reproduction."""
    import os
    import platform

    import torch

    lines = ["## Run", ""]
    info = out / "data" / "info.json"
    if info.is_file():
        doc = json.loads(info.read_text(encoding="utf-8"))
        totals, suite = doc.get("totals", {}), doc.get("config", {}).get("suite", "?")
        lines.append(
            f"* Dataset: {totals.get('frames', '?')} frames in {totals.get('episodes', '?')} "
            f"expert episodes of the `{suite}` suite (`data/info.json`)."
        )
    lines.append(
        f"* Machine: {platform.platform()}, {_cpu_name()}, "
        f"{len(os.sched_getaffinity(0))} cores, torch {torch.__version__}."
    )
    return [*lines, ""]


def _cpu_name() -> str:
    """The processor's model name (``/proc/cpuinfo`` on Linux), else what platform knows."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def write_tables(protocol: Protocol, out: str | Path) -> Path:
    """Write ``tables.md``, ``tables.json`` and the plots from the finished models in ``out``;
    returns the path of ``tables.md``."""
    out = Path(out)
    lines = [
        f"# P-CSG reproduction, protocol `{protocol.name}`",
        "",
        f"Protocol: `{json.dumps(protocol.to_dict(), sort_keys=True)}`.",
        "",
        *_run_lines(out),
    ]
    doc: dict[str, Any] = {"protocol": protocol.to_dict()}
    for name in ("I", "II"):
        table_lines, doc[name] = _metric_table(name, out, protocol)
        if doc[name]["rows"]:
            png = plot_table(name, doc[name]["rows"], out / f"table_{name}.png")
            table_lines += [f"![Table {name}]({png.name})", ""]
        lines += table_lines
    table_lines, doc["III"] = _efficiency_table(out)
    lines += table_lines
    write_json_atomic(out / TABLES_JSON, doc)
    path = out / TABLES_MD
    atomic_write_bytes(path, "\n".join(lines).encode())
    return path
