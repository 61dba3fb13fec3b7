"""Trained checkpoints shipped inside the package, checked against their content hash on load.

``load_pretrained("pcsg-small")`` returns the P-CSG agent of the ``cpu`` reproduction protocol
(``results/reproduce-cpu``: the model, its training curves and its benchmark-v2 scores;
``results/reference/pcsg-small``: its scores on the current benchmark), so a user can drive,
evaluate or compare against P-CSG without training it first. ``pcsg-bench evaluate --agent pcsg``
uses it when no ``--checkpoint`` is given (:data:`DEFAULT_CHECKPOINTS`).

The checkpoint folders live in ``pcsg_bench/agents/shipped/<name>/`` (``config.json`` +
``model.pt``, the layout of ``pcsg-bench train``'s ``best/``), installed as package data. Each is
hashed on load (:func:`~pcsg_bench.core.content_hash.content_hash`, ~30 ms for 10 MB) and refused
when it differs from :data:`PRETRAINED`'s hash: a half-written or edited copy never drives under
the shipped model's name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pcsg_bench.agents.base import Agent
from pcsg_bench.core.content_hash import content_hash

__all__ = [
    "DEFAULT_CHECKPOINTS",
    "PRETRAINED",
    "PretrainedModel",
    "load_pretrained",
    "pretrained_checkpoint",
]

#: Where the shipped checkpoint folders are (package data).
PRETRAINED_DIR = Path(__file__).with_name("shipped")


@dataclass(frozen=True)
class PretrainedModel:
    """One shipped checkpoint.

    Attributes:
        name: Its name (``load_pretrained(name)``), also its folder under ``shipped/``.
        agent: The registered agent that drives it (``make_agent(agent, checkpoint=...)``).
        content_hash: ``sha256:...`` of the folder (:func:`content_hash`).
        source: Where its training run is recorded (a folder of this repository).
        scores: Where its evaluation on the current benchmark version is recorded (a folder of
            this repository holding ``results.json``).
    """

    name: str
    agent: str
    content_hash: str
    source: str
    scores: str


#: The shipped checkpoints by name.
PRETRAINED: dict[str, PretrainedModel] = {
    "pcsg-small": PretrainedModel(
        name="pcsg-small",
        agent="pcsg",
        content_hash="sha256:d1104a45951ca85c688112fcc328bb855923f3e42075410f1f8e9b54c900565c",
        source="results/reproduce-cpu/models/pcsg",
        scores="results/reference/pcsg-small/town05-long-like",
    ),
}

#: The shipped checkpoint a registered agent drives when it is given none.
DEFAULT_CHECKPOINTS = {"pcsg": "pcsg-small"}


def pretrained_checkpoint(name: str) -> Path:
    """The folder of the shipped checkpoint ``name``, after checking its content hash.

    Raises:
        ValueError: ``name`` is not a shipped checkpoint (the names listed), or its files differ
            from the shipped ones (hash mismatch: reinstall the package).
        FileNotFoundError: Its folder is missing from this installation.
    """
    model = PRETRAINED.get(name)
    if model is None:
        raise ValueError(f"no pretrained model {name!r}; the shipped ones: {sorted(PRETRAINED)}")
    folder = PRETRAINED_DIR / model.name
    if not folder.is_dir():
        raise FileNotFoundError(
            f"pretrained model {name!r} is missing from this installation ({folder}); "
            "reinstall pcsg-bench"
        )
    found = content_hash(folder)
    if found != model.content_hash:
        raise ValueError(
            f"pretrained model {name!r} at {folder} has content hash {found}, expected "
            f"{model.content_hash}: the files were changed or damaged; reinstall pcsg-bench"
        )
    return folder


def load_pretrained(name: str, **agent_kwargs: Any) -> Agent:
    """The agent driving the shipped checkpoint ``name`` (e.g. ``"pcsg-small"``).

    Args:
        name: A key of :data:`PRETRAINED`.
        **agent_kwargs: Passed to the agent (``device``, ``threads``, ``controller``).

    Raises:
        ValueError, FileNotFoundError: As :func:`pretrained_checkpoint`.
    """
    from pcsg_bench.agents.registry import make_agent

    folder = pretrained_checkpoint(name)
    return make_agent(PRETRAINED[name].agent, checkpoint=folder, **agent_kwargs)
