"""Run labels and checkpoint references (pcsg_bench.leaderboard.labels)."""

from __future__ import annotations

import numpy as np
import pytest

from pcsg_bench.agents.base import Agent
from pcsg_bench.leaderboard.labels import (
    CheckpointRef,
    agent_display_name,
    check_label,
    default_label,
)


class _Unnamed(Agent):
    def act(self, obs: dict) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)


def test_default_label_is_the_agent_and_the_checkpoint_name(tmp_path):
    assert default_label("expert") == "expert"
    assert default_label("pcsg", "runs/pcsg/best") == "pcsg@best"
    assert default_label("pcsg", "runs/pcsg/best/") == "pcsg@best"
    (tmp_path / "last").mkdir()
    assert default_label("sb3", tmp_path / "last" / ".") == "sb3@last"


def test_the_agent_name_of_a_class_path():
    named = _Unnamed()
    named.name = "mine"
    assert agent_display_name("my_mod:Unnamed", named) == "mine"
    # The base class's placeholder name says nothing: the class name is used.
    assert agent_display_name("my_mod:Unnamed", _Unnamed()) == "Unnamed"


def test_labels_are_checked_and_checkpoint_refs_round_trip():
    assert check_label("pcsg @ best (ablation: no CSG)") == "pcsg @ best (ablation: no CSG)"
    for bad in ("", "  ", "tab\there", 3):
        with pytest.raises(ValueError, match="label"):
            check_label(bad)
    ref = CheckpointRef("run/best", "/abs/run/best", "sha256:00")
    assert CheckpointRef.from_json(ref.to_json()) == ref
    assert CheckpointRef.from_plan({"checkpoint": None, "checkpoint_hash": None}) is None
