"""Upper bounds on the counts a user types or a file carries, checked before any work starts.

A count far beyond any real run (``collect --episodes 10**12``, a suite file with
``columns: 1e9``) would otherwise hang for hours, fill the disk or die in a ``MemoryError``
traceback after leaving a half-made folder. Each limit here is orders of magnitude above what
the benchmark's largest protocol uses, and :func:`check_at_most` names it in a one-line error.
"""

from __future__ import annotations

__all__ = [
    "MAX_DAGGER_ITERATIONS",
    "MAX_EPISODES",
    "MAX_EPOCHS",
    "MAX_FRAMES",
    "MAX_RL_STEPS",
    "MAX_SUITE_ROUTES",
    "MAX_TOWN_GRID",
    "MAX_VIDEO_STEPS",
    "check_at_most",
]

#: Episodes of one collection [-]: 10^6 ≈ 200 M frames, years of a 2-core machine.
MAX_EPISODES = 1_000_000
#: Frames of one collection [-]: 10^8 small-preset frames ≈ 500 GB of episode files.
MAX_FRAMES = 100_000_000
#: Epochs of one training run [-].
MAX_EPOCHS = 100_000
#: DAgger iterations of one run [-].
MAX_DAGGER_ITERATIONS = 1_000
#: Environment steps of one RL run [steps]: 10^10 ≈ 3 years at 100 steps/s.
MAX_RL_STEPS = 10_000_000_000
#: Routes of a generated suite [-] (Town05 Long has 10, the training suites a few hundred).
MAX_SUITE_ROUTES = 10_000
#: Grid nodes of a town along either axis [-]: 64 nodes ≈ 10 km of town side.
MAX_TOWN_GRID = 64
#: Steps of a rendered video [steps]: 10^6 ≈ 28 h of driving at 10 Hz.
MAX_VIDEO_STEPS = 1_000_000


def check_at_most(name: str, value: int | float, limit: int | float, unit: str = "") -> None:
    """Raise a one-line ``ValueError`` naming ``limit`` when ``value`` exceeds it.

    Args:
        name: What the user gave (``--episodes``, ``TownSpec.columns``).
        value: Its value.
        limit: The largest accepted value.
        unit: The unit of both, for the message ("frames", "m").
    """
    if value > limit:
        unit_txt = f" {unit}" if unit else ""
        raise ValueError(
            f"{name} = {value:,} is over the limit of {limit:,}{unit_txt} "
            "(pcsg_bench.core.bounds): split the work or give a smaller value"
        )
