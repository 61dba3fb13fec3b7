"""The agent registry: names, ``module:Class`` paths, and modules in the current folder."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from pcsg_bench.agents.registry import agent_factory, make_agent
from pcsg_bench.agents.route_follower import RouteFollower

AGENT_SOURCE = """
import numpy as np

from pcsg_bench.agents.base import Agent


class MyAgent(Agent):
    name = "my agent"

    def act(self, obs):
        return np.zeros(3, dtype=np.float32)
"""


@pytest.fixture
def module_in_cwd(tmp_path, monkeypatch, request):
    """Write ``<name>.py`` into tmp_path, make tmp_path the working directory; returns a writer."""
    monkeypatch.chdir(tmp_path)

    def write(name: str, source: str = AGENT_SOURCE) -> str:
        (tmp_path / f"{name}.py").write_text(source)
        request.addfinalizer(lambda: sys.modules.pop(name, None))
        return name

    return write


def test_registered_names_and_paths_resolve():
    assert agent_factory("route_follower") is RouteFollower
    assert agent_factory("pcsg_bench.agents.route_follower:RouteFollower") is RouteFollower
    with pytest.raises(ValueError, match="unknown agent 'nope'"):
        agent_factory("nope")
    with pytest.raises(ValueError, match="has no attribute 'Nope'"):
        agent_factory("pcsg_bench.agents.route_follower:Nope")


def test_a_module_of_the_current_folder_resolves_and_sys_path_is_restored(module_in_cwd):
    name = module_in_cwd("registry_cwd_agent")
    assert importlib.util.find_spec(name) is None  # not importable by Python's own rules
    path_before = list(sys.path)
    agent = make_agent(f"{name}:MyAgent")
    assert type(agent).__name__ == "MyAgent" and agent.name == "my agent"
    assert sys.path == path_before  # the folder was on sys.path only for the import
    assert importlib.util.find_spec(f"{name}_other") is None


def test_a_missing_module_or_dependency_is_named(module_in_cwd, tmp_path):
    with pytest.raises(ValueError) as info:
        agent_factory("registry_no_such_module:MyAgent")
    message = str(info.value)
    assert "registry_no_such_module" in message and str(tmp_path) in message
    # A module that is found but imports a missing package: that package is the error.
    name = module_in_cwd("registry_bad_dep", "import registry_missing_dependency\n")
    path_before = list(sys.path)
    with pytest.raises(ValueError, match="No module named 'registry_missing_dependency'"):
        agent_factory(f"{name}:MyAgent")
    assert sys.path == path_before
