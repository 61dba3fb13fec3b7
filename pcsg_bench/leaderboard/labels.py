"""Run labels: the name an evaluation is ranked under, and the checkpoint it names.

A label names one evaluated model: an agent and the checkpoint it drove with, so the best and
the last checkpoint of one agent (or two ablations) are two leaderboard rows. ``evaluate
--label NAME`` sets it; by default it is :func:`default_label`: the agent's name, plus
:data:`LABEL_SEPARATOR` and the checkpoint's folder (or file) name when there is one
(``pcsg@best`` for ``--agent pcsg --checkpoint runs/pcsg/best``). The agent's name is the
registered name for a registered agent and the instance's ``name`` for a ``module:Class`` one
(:func:`agent_display_name`).

``results.json`` records ``meta.label`` and ``meta.checkpoint`` (:class:`CheckpointRef`: the
path as given, resolved, and its content hash). Files written before labels existed get
:func:`default_label` of their recorded agent and checkpoint when loaded.

A label is display text, not a file name: anything derived from it on disk goes through
:func:`~pcsg_bench.core.file_names.safe_file_name`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pcsg_bench.agents.base import Agent
from pcsg_bench.core.json_checks import check_mapping, check_str

__all__ = [
    "LABEL_SEPARATOR",
    "MAX_LABEL_CHARS",
    "CheckpointRef",
    "agent_display_name",
    "check_label",
    "default_label",
]

#: Between the agent's name and the checkpoint's name in a default label (``pcsg@best``).
LABEL_SEPARATOR = "@"

#: Longest label [characters]: a table cell, not a paragraph.
MAX_LABEL_CHARS = 200


def check_label(label: Any) -> str:
    """``label`` if it is a usable label: a non-empty single line of printable text.

    Raises:
        ValueError: naming the problem (not a string, empty, control characters, too long).
    """
    check_str("label", label)
    if not label.strip():
        raise ValueError("label must not be empty")
    if not label.isprintable():
        raise ValueError(f"label must be one line of printable text, got {label!r}")
    if len(label) > MAX_LABEL_CHARS:
        raise ValueError(f"label must be at most {MAX_LABEL_CHARS} characters, got {len(label)}")
    return label


def default_label(agent_name: str, checkpoint: str | os.PathLike[str] | None = None) -> str:
    """``agent_name``, plus ``@`` and the checkpoint's last path component when there is one.

    The component is taken from the resolved path, so ``.`` or ``best/`` name the folder.
    """
    if checkpoint is None:
        return agent_name
    return f"{agent_name}{LABEL_SEPARATOR}{Path(checkpoint).resolve().name}"


def agent_display_name(spec: str, agent: Agent) -> str:
    """The agent's name in a default label: its ``name``, or the class of ``module:Class``.

    An agent that keeps the base class's placeholder name (``Agent.name``) is called by the
    attribute part of ``spec`` (``MyAgent`` for ``my_agent:MyAgent``) rather than ``agent``.
    """
    name = getattr(agent, "name", None)
    if isinstance(name, str) and name.strip() and name != Agent.name:
        return name
    return spec.rpartition(":")[2] or spec


@dataclass(frozen=True)
class CheckpointRef:
    """The checkpoint an evaluation drove with (``meta.checkpoint`` of results.json).

    Attributes:
        path: The path as given (``--checkpoint``), relative paths kept.
        resolved: The absolute path it resolved to when the evaluation ran.
        hash: :func:`~pcsg_bench.core.content_hash.content_hash` of its files (``sha256:...``).
    """

    path: str
    resolved: str
    hash: str

    def to_json(self) -> dict[str, str]:
        """``{"path", "resolved", "hash"}``."""
        return {"path": self.path, "resolved": self.resolved, "hash": self.hash}

    @classmethod
    def from_json(cls, data: Any) -> CheckpointRef:
        """Parse ``meta.checkpoint``.

        Raises:
            ValueError: naming the missing or mistyped field.
        """
        data = check_mapping("meta.checkpoint", data)
        return cls(
            **{
                k: check_str(f"meta.checkpoint.{k}", data.get(k))
                for k in ("path", "resolved", "hash")
            }
        )

    @classmethod
    def from_plan(cls, plan: Mapping[str, Any]) -> CheckpointRef | None:
        """What an older file's ``meta.plan`` says of its checkpoint (given path unknown)."""
        resolved, digest = plan.get("checkpoint"), plan.get("checkpoint_hash")
        if isinstance(resolved, str) and isinstance(digest, str):
            return cls(path=resolved, resolved=resolved, hash=digest)
        return None
