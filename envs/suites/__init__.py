"""Route suites: named, ordered collections of routes, the registry, suite files and generation.

Importing this package registers the built-in suites (``training``, ``smoke``) and the
evaluation suites on the held-out town (``town05-long-like``, ``town05-short-like``).
A suite file (:mod:`~pcsg_bench.envs.suites.files`) is accepted wherever a suite name is.
"""

from pcsg_bench.envs.suites import builtin, town05  # noqa: F401  (registers the fixed suites)
from pcsg_bench.envs.suites.registry import (
    get_route,
    get_suite,
    is_suite_path,
    list_suites,
    register_suite,
)
from pcsg_bench.envs.suites.suite import RouteSuite

__all__ = [
    "RouteSuite",
    "get_route",
    "get_suite",
    "is_suite_path",
    "list_suites",
    "register_suite",
]
