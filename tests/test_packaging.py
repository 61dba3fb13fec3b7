"""Packaging: every package folder is installed under pcsg_bench.*, nothing at top level."""

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
MAPPING = {
    "pcsg_bench": "pcsg_bench",
    "pcsg_bench.envs": "envs",
    "pcsg_bench.agents": "agents",
    "pcsg_bench.expert": "expert",
}


def test_every_package_folder_is_listed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    assert config["tool"]["setuptools"]["package-dir"] == MAPPING
    found = set()
    for name, folder in MAPPING.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([name, *rel.parts]) if rel.parts else name)
    # Data-only folders (the shipped checkpoints) are listed with their package data.
    data_only = set(config["tool"]["setuptools"].get("package-data", {})) - found
    assert data_only == {"pcsg_bench.agents.shipped"}
    assert found | data_only == listed


def test_console_script():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["project"]["scripts"] == {"pcsg-bench": "pcsg_bench.cli:main"}


def test_license_file_is_the_mit_license_pyproject_declares():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["project"]["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text


def test_citation_file_cites_the_software_and_the_paper():
    import re

    text = (ROOT / "CITATION.cff").read_text()
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    fields = dict(re.findall(r"^([a-z-]+): (.+)$", text, flags=re.MULTILINE))
    assert fields["cff-version"] == "1.2.0" and fields["type"] == "software"
    assert fields["version"] == config["project"]["version"] and fields["license"] == "MIT"
    assert "references:" in text
    assert "Penalty-Based Imitation Learning With Cross Semantics Generation Sensor Fusion" in text
