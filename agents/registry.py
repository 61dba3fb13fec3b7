"""Agents by name (one dict) or as ``module:Class``.

A ``module:Class`` path is imported as Python imports it (installed packages, ``PYTHONPATH``);
when the module is not found there it is looked for in the current working directory, so
``pcsg-bench evaluate --agent my_agent:MyAgent`` works from the folder holding ``my_agent.py``
(see :func:`_import_agent_module`).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

from pcsg_bench.agents.base import Agent

__all__ = ["AGENTS", "agent_factory", "agent_names", "make_agent", "register_agent"]

# name -> "module:attribute" (imported lazily so that listing agents never imports torch).
AGENTS: dict[str, str] = {
    "expert": "pcsg_bench.expert.autopilot:Expert",
    "no-rules": "pcsg_bench.expert.autopilot:no_rules_expert",
    "expert_waypoints": "pcsg_bench.expert.labeller:ExpertWaypointAgent",
    "random": "pcsg_bench.agents.random_agent:RandomAgent",
    "route_follower": "pcsg_bench.agents.route_follower:RouteFollower",
    "pcsg": "pcsg_bench.agents.driving:PCSGAgent",
    "late_fusion": "pcsg_bench.agents.driving:LateFusionAgent",
    "transfuser": "pcsg_bench.agents.driving:TransFuserAgent",
    "geometric_fusion": "pcsg_bench.agents.driving:GeometricFusionAgent",
    "transfuser_plus": "pcsg_bench.agents.driving:TransFuserPlusAgent",
    "privileged": "pcsg_bench.agents.driving:PrivilegedStudentAgent",
    "interfuser": "pcsg_bench.agents.interfuser.agent:InterFuserAgent",
    "sb3": "pcsg_bench.rl.agent:SB3Agent",
}


def register_agent(name: str, target: str | Callable[..., Agent]) -> None:
    """Register an agent factory under ``name`` (a ``"module:Class"`` string or a callable)."""
    AGENTS[name] = target


def agent_names() -> list[str]:
    """The registered agent names."""
    return sorted(AGENTS)


def _is_missing(exc: ModuleNotFoundError, module_name: str) -> bool:
    """Whether ``exc`` says ``module_name`` itself (or a package above it) is missing.

    A module that exists but imports a missing dependency raises for the dependency's name: that
    error is the user's to see, not a reason to look elsewhere.
    """
    parts = module_name.split(".")
    return exc.name in {".".join(parts[: i + 1]) for i in range(len(parts))}


def _import_agent_module(module_name: str) -> ModuleType:
    """Import ``module_name``; when it is not importable, from the current working directory.

    The working directory is put at the front of ``sys.path`` only while the module is imported
    and removed afterwards (whether the import worked or not), so later imports of other names
    are not shadowed by files that happen to lie in the folder a command was started from. The
    module, and whatever it imports at import time, stay in ``sys.modules``; a module it imports
    later (inside a function) from that folder is not found: install the package or set
    ``PYTHONPATH`` for such layouts.

    Raises:
        ValueError: the module is found in neither place (the message names both), or it fails
            to import a dependency.
    """
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        cwd = os.getcwd()
        if not _is_missing(exc, module_name) or cwd in sys.path or "" in sys.path:
            raise ValueError(f"cannot import agent module {module_name!r}: {exc}") from exc
    sys.path.insert(0, cwd)
    try:
        importlib.invalidate_caches()  # the file may have been written after the last lookup
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ValueError(
            f"cannot import agent module {module_name!r}: {exc} (looked on sys.path and in the "
            f"current folder {cwd}; set PYTHONPATH or install the package)"
        ) from exc
    finally:
        sys.path.remove(cwd)


def _resolve(target: str | Callable[..., Agent]) -> Callable[..., Agent]:
    if callable(target):
        return target
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise ValueError(f"agent path {target!r} must look like 'package.module:ClassName'")
    module = _import_agent_module(module_name)
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ValueError(f"module {module_name!r} has no attribute {attr!r}") from None


def agent_factory(spec: str) -> Callable[..., Agent]:
    """The factory (class or function) of a registered name or a ``module:Class`` path.

    Raises:
        ValueError: Unknown name (the message lists the registered ones) or bad path.
    """
    if spec in AGENTS:
        return _resolve(AGENTS[spec])
    if ":" in spec:
        return _resolve(spec)
    raise ValueError(
        f"unknown agent {spec!r}; registered agents: {agent_names()} (or give module:Class)"
    )


def make_agent(spec: str, **kwargs: Any) -> Agent:
    """Build an agent from a registered name or a ``module:Class`` path.

    A registered agent with a shipped checkpoint (``pcsg``:
    :data:`~pcsg_bench.agents.pretrained.DEFAULT_CHECKPOINTS`) drives it when no ``checkpoint``
    is given.

    Raises:
        ValueError: Unknown name (the message lists the registered ones) or bad path.
    """
    from pcsg_bench.agents.pretrained import DEFAULT_CHECKPOINTS, pretrained_checkpoint

    if kwargs.get("checkpoint") is None and spec in DEFAULT_CHECKPOINTS:
        kwargs["checkpoint"] = pretrained_checkpoint(DEFAULT_CHECKPOINTS[spec])
    agent = agent_factory(spec)(**kwargs)
    if not isinstance(agent, Agent):
        raise ValueError(f"{spec!r} did not build a pcsg_bench Agent (got {type(agent).__name__})")
    return agent
