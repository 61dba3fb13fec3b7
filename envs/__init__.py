"""The simulated urban world and the Gymnasium environment (import name ``pcsg_bench.envs``).

Sub-packages, lowest layer first (``docs/architecture.md``):

* :mod:`~pcsg_bench.envs.road`: frames, lanes, the town model and its builder, the town registry,
  traffic signals, routes.
* :mod:`~pcsg_bench.envs.actors`: actor kinds, the ego, traffic, pedestrians, scenarios, contacts.
* :mod:`~pcsg_bench.envs.world` (one step of everything), :mod:`~pcsg_bench.envs.criteria` (the
  LB1.0 monitors), :mod:`~pcsg_bench.envs.render` and :mod:`~pcsg_bench.envs.video`.
* :mod:`~pcsg_bench.envs.sensors`: camera, LiDAR BEV, privileged labels.
* :mod:`~pcsg_bench.envs.suites`: named route suites, suite files, suite generation.
* :mod:`~pcsg_bench.envs.urban_env`: ``PCSGUrban-v0``.

The names users need most are importable from here (lazily, so ``import pcsg_bench.envs`` stays
cheap): ``build_town``, ``TownSpec``, ``register_town``, ``get_town``, ``RouteSpec``,
``RouteSuite``, ``register_suite``, ``get_suite``, ``get_route``, ``generate_suite``,
``save_suite``, ``load_suite_file`` and ``PCSGUrbanEnv``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from types import ModuleType
from typing import Any

_PUBLIC: dict[str, str] = {
    "build_town": "pcsg_bench.envs.road.town",
    "TownSpec": "pcsg_bench.envs.road.town",
    "register_town": "pcsg_bench.envs.road.towns",
    "get_town": "pcsg_bench.envs.road.towns",
    "RouteSpec": "pcsg_bench.envs.road.routes",
    "RouteSuite": "pcsg_bench.envs.suites",
    "register_suite": "pcsg_bench.envs.suites",
    "get_suite": "pcsg_bench.envs.suites",
    "get_route": "pcsg_bench.envs.suites",
    "generate_suite": "pcsg_bench.envs.suites.generation",
    "save_suite": "pcsg_bench.envs.suites.files",
    "load_suite_file": "pcsg_bench.envs.suites.files",
    "PCSGUrbanEnv": "pcsg_bench.envs.urban_env",
}

# Modules of release 0.1.0 that moved into the sub-packages: the old import paths keep working
# (with a DeprecationWarning) so that code written against the 0.1 README does not break.
_MOVED: dict[str, str] = {
    "pcsg_bench.envs.frame": "pcsg_bench.envs.road.frame",
    "pcsg_bench.envs.lanes": "pcsg_bench.envs.road.lanes",
    "pcsg_bench.envs.town": "pcsg_bench.envs.road.town",
    "pcsg_bench.envs.towns": "pcsg_bench.envs.road.towns",
    "pcsg_bench.envs.signals": "pcsg_bench.envs.road.signals",
    "pcsg_bench.envs.routes": "pcsg_bench.envs.road.routes",
    "pcsg_bench.envs.suite_files": "pcsg_bench.envs.suites.files",
    "pcsg_bench.envs.suite_generation": "pcsg_bench.envs.suites.generation",
}

# The new module's own spec while the import machinery handles it under the old name (per name:
# two threads may resolve two old names at once).
_OWN_SPECS: dict[str, Any] = {}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])


class _MovedModule(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Resolves an old module path to the module at its new place (the same module object)."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if fullname not in _MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: Any) -> ModuleType:
        new = _MOVED[spec.name]
        warnings.warn(
            f"{spec.name} moved to {new}; import it from there",
            DeprecationWarning,
            stacklevel=2,  # the importing line (warnings skips importlib's own frames)
        )
        module = importlib.import_module(new)
        _OWN_SPECS[spec.name] = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # The module is the new one, already executed: nothing to run. The import machinery has
        # just pointed its __spec__ at the old name (keyed by it); give the module back its own.
        module.__spec__ = _OWN_SPECS.pop(module.__spec__.name)


if not any(isinstance(f, _MovedModule) for f in sys.meta_path):
    sys.meta_path.append(_MovedModule())
