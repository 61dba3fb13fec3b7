"""The numbers of the P-CSG paper (ITSC 2023) that ``pcsg-bench reproduce`` puts beside its own.

Tables I and II: CARLA Town05 Long, mean ± std over 3 evaluation seeds, in the column order of
the leaderboard's :data:`~pcsg_bench.leaderboard.report.PAPER_COLUMNS`. Table III: parameters
[M], total training frames [K], training time [min/epoch] and inference time [s/frame], on one
NVIDIA RTX 6000 with 30 CPU cores.
"""

from __future__ import annotations

from dataclasses import dataclass

from pcsg_bench.leaderboard.report import PAPER_COLUMNS

__all__ = [
    "PAPER_TABLE_I",
    "PAPER_TABLE_II",
    "PAPER_TABLE_III",
    "PaperEfficiency",
    "PaperRow",
]


@dataclass(frozen=True)
class PaperRow:
    """One row of Table I or II as printed: ``(mean, std)`` per column of the leaderboard's
    :data:`~pcsg_bench.leaderboard.report.PAPER_COLUMNS` (the paper's own order)."""

    values: tuple[tuple[float, float], ...]


def _row(*pairs: tuple[float, float]) -> PaperRow:
    assert len(pairs) == len(PAPER_COLUMNS)
    return PaperRow(tuple(pairs))


#: Table I: the baselines, by reproduction model name.
PAPER_TABLE_I = {
    "pcsg": _row(
        (56.38, 4.18),
        (94.00, 1.75),
        (0.61, 0.05),
        (0.00, 0.00),
        (0.08, 0.02),
        (0.00, 0.00),
        (0.03, 0.01),
        (0.01, 0.01),
    ),
    "transfuser": _row(
        (34.50, 2.54),
        (61.16, 4.75),
        (0.56, 0.06),
        (0.01, 0.01),
        (0.58, 0.07),
        (0.38, 0.05),
        (0.12, 0.03),
        (0.05, 0.02),
    ),
    "transfuser_plus": _row(
        (36.19, 0.90),
        (70.13, 6.80),
        (0.51, 0.03),
        (0.00, 0.00),
        (0.40, 0.13),
        (0.04, 0.03),
        (0.11, 0.10),
        (0.04, 0.01),
    ),
    "interfuser": _row(
        (50.64, 3.51),
        (89.13, 4.12),
        (0.57, 0.05),
        (0.00, 0.00),
        (0.09, 0.04),
        (0.01, 0.01),
        (0.02, 0.01),
        (0.04, 0.01),
    ),
    "geometric_fusion": _row(
        (31.30, 5.2),
        (57.17, 11.6),
        (0.54, 0.04),
        (0.01, 0.01),
        (0.43, 0.08),
        (0.02, 0.01),
        (0.11, 0.02),
        (0.08, 0.04),
    ),
    "late_fusion": _row(
        (32.43, 6.72),
        (60.41, 4.23),
        (0.61, 0.06),
        (0.03, 0.02),
        (0.12, 0.03),
        (0.02, 0.01),
        (0.06, 0.02),
        (0.06, 0.02),
    ),
}

#: Table II: the ablations, by reproduction model name (P-CSG's row is Table I's).
PAPER_TABLE_II = {
    "pcsg": PAPER_TABLE_I["pcsg"],
    "no_csg": _row(
        (42.77, 7.78),
        (83.23, 1.86),
        (0.51, 0.11),
        (0.03, 0.01),
        (0.15, 0.04),
        (0.04, 0.03),
        (0.04, 0.00),
        (0.02, 0.00),
    ),
    "no_penalty": _row(
        (34.98, 5.64),
        (76.20, 13.43),
        (0.51, 0.18),
        (0.01, 0.00),
        (0.15, 0.11),
        (0.03, 0.01),
        (0.05, 0.02),
        (0.05, 0.01),
    ),
    "lambda_red_0.3": _row(
        (37.19, 8.87),
        (82.40, 1.60),
        (0.48, 0.09),
        (0.01, 0.00),
        (0.11, 0.03),
        (0.04, 0.01),
        (0.06, 0.01),
        (0.01, 0.00),
    ),
    "lambda_red_0.7": _row(
        (45.02, 5.54),
        (69.35, 1.90),
        (0.70, 0.07),
        (0.01, 0.01),
        (0.09, 0.07),
        (0.00, 0.00),
        (0.04, 0.01),
        (0.01, 0.00),
    ),
    "lambda_speed_0.005": _row(
        (53.20, 7.02),
        (87.55, 5.73),
        (0.62, 0.10),
        (0.03, 0.01),
        (0.07, 0.01),
        (0.00, 0.00),
        (0.05, 0.02),
        (0.02, 0.02),
    ),
    "lambda_speed_0.05": _row(
        (49.43, 6.73),
        (93.87, 5.51),
        (0.53, 0.02),
        (0.01, 0.01),
        (0.09, 0.04),
        (0.00, 0.00),
        (0.05, 0.02),
        (0.01, 0.00),
    ),
    "lambda_stop_0.3": _row(
        (47.30, 3.58),
        (92.21, 4.52),
        (0.51, 0.07),
        (0.00, 0.00),
        (0.11, 0.02),
        (0.00, 0.00),
        (0.05, 0.02),
        (0.03, 0.01),
    ),
    "lambda_stop_0.7": _row(
        (47.35, 4.97),
        (94.45, 3.95),
        (0.50, 0.06),
        (0.01, 0.01),
        (0.13, 0.03),
        (0.00, 0.00),
        (0.05, 0.00),
        (0.01, 0.01),
    ),
}


@dataclass(frozen=True)
class PaperEfficiency:
    """One row of Table III.

    Attributes:
        params_m: Parameters [M].
        frames_k: Total training frames [K].
        minutes_per_epoch: Training time [min/epoch] (mean of 20 consecutive epochs).
        seconds_per_frame: Inference time [s/frame] (mean of 100 frames).
    """

    params_m: float
    frames_k: float
    minutes_per_epoch: float
    seconds_per_frame: float


#: Table III: efficiency, by reproduction model name.
PAPER_TABLE_III = {
    "pcsg": PaperEfficiency(36, 209, 33, 0.043),
    "interfuser": PaperEfficiency(53, 232, 112, 0.312),
    "transfuser_plus": PaperEfficiency(168, 164, 199, 0.071),
}
