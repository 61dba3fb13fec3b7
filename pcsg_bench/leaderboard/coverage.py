"""Which route × seed runs a leaderboard row covers, and the refusal to rank unequal ones.

Two driving scores are comparable only when measured on the same routes with the same
evaluation seeds: a mean over 10 short routes is not a mean over 8 long ones. The leaderboard
therefore refuses rows whose runs differ (:func:`check_same_runs`, a one-line ValueError naming
the rows, their inputs and the difference) unless mixing is asked for (``leaderboard
--allow-mixed``), and every table shows each row's routes × seeds (:meth:`RunCoverage.text`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["MAX_LISTED", "RunCoverage", "check_same_runs"]

#: Route ids listed by name in a difference before the rest is counted.
MAX_LISTED = 3


@dataclass(frozen=True)
class RunCoverage:
    """The route × seed runs of one leaderboard row.

    Attributes:
        label: The row's label.
        sources: The inputs (result folders or files) the row was built from.
        runs: Every (suite, route id, seed) the row has a record of.
    """

    label: str
    sources: tuple[str, ...]
    runs: frozenset[tuple[str, str, int]]

    @classmethod
    def of(
        cls, label: str, sources: Iterable[str], runs: Iterable[tuple[str, str, int]]
    ) -> RunCoverage:
        """Build one from any iterables."""
        return cls(label, tuple(sources), frozenset(runs))

    @property
    def routes(self) -> frozenset[tuple[str, str]]:
        """The (suite, route id) pairs."""
        return frozenset((suite, rid) for suite, rid, _ in self.runs)

    @property
    def seeds(self) -> tuple[int, ...]:
        """The evaluation seeds, ascending."""
        return tuple(sorted({seed for _, _, seed in self.runs}))

    @property
    def complete(self) -> bool:
        """Whether every route was run with every seed."""
        return len(self.runs) == len(self.routes) * len(self.seeds)

    def text(self) -> str:
        """``routes × seeds`` (``"10 × 3"``), plus the run count when some are missing."""
        grid = f"{len(self.routes)} × {len(self.seeds)}"
        return grid if self.complete else f"{grid} ({len(self.runs)} runs)"

    def describe(self) -> str:
        """The row, its inputs and its runs, for error messages."""
        return (
            f"{self.label!r} ({', '.join(self.sources)}: {len(self.routes)} routes × seeds "
            f"{list(self.seeds)})"
        )


def _listed(routes: Iterable[tuple[str, str]]) -> str:
    names = sorted(rid for _, rid in routes)
    more = f" and {len(names) - MAX_LISTED} more" if len(names) > MAX_LISTED else ""
    return ", ".join(names[:MAX_LISTED]) + more


def _difference(row: RunCoverage, reference: RunCoverage) -> str:
    """How ``row``'s runs differ from ``reference``'s (non-empty when they do)."""
    parts = []
    if missing := reference.routes - row.routes:
        parts.append(f"lacks routes {_listed(missing)}")
    if extra := row.routes - reference.routes:
        parts.append(f"has other routes {_listed(extra)}")
    if row.seeds != reference.seeds:
        parts.append(f"seeds {list(row.seeds)} instead of {list(reference.seeds)}")
    if not parts and row.runs != reference.runs:
        parts.append(f"{len(row.runs)} route × seed runs instead of {len(reference.runs)}")
    return ", ".join(parts)


def check_same_runs(rows: Sequence[RunCoverage]) -> None:
    """Refuse rows that do not all cover the same route × seed runs.

    Args:
        rows: The rows to rank together; the first is the reference the others are compared to.

    Raises:
        ValueError: one line naming the reference and each differing row (its inputs and what
            differs), e.g. ``cannot rank runs on different routes or seeds: 'expert' (runs/e: 1
            routes × seeds [0]) lacks routes smoke/stop-right, compared with 'pcsg@best' (...);
            evaluate them on the same routes and seeds, or pass --allow-mixed``.
    """
    if not rows:
        return
    reference = rows[0]
    differing = [(row, _difference(row, reference)) for row in rows[1:]]
    differing = [(row, diff) for row, diff in differing if diff]
    if differing:
        listed = "; ".join(f"{row.describe()} {diff}" for row, diff in differing)
        raise ValueError(
            f"cannot rank runs on different routes or seeds: {listed}, compared with "
            f"{reference.describe()}; evaluate them on the same routes and seeds, or pass "
            "--allow-mixed (allow_mixed=True) to rank them anyway"
        )
