"""Check the import-linter contracts of ``pyproject.toml`` (``[tool.importlinter]``).

The package is laid out with ``package-dir`` (``envs/`` is ``pcsg_bench.envs`` and so on), which
import-linter cannot follow in a source checkout: it walks the root package's folder. This
script copies the sources into the installed layout in a temporary folder and runs
``lint-imports`` there. Usage: ``python scripts/lint_imports.py`` (exit status of lint-imports).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def stage(target: Path) -> None:
    """Copy every mapped package folder to its import path under ``target``."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mapping: dict[str, str] = config["tool"]["setuptools"]["package-dir"]
    # Parents first, so that a sub-package lands inside its parent's copy.
    for name, folder in sorted(mapping.items(), key=lambda item: item[0].count(".")):
        shutil.copytree(
            ROOT / folder,
            target / Path(*name.split(".")),
            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
            dirs_exist_ok=True,
        )


def main() -> int:
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or "lint-imports"
    with tempfile.TemporaryDirectory(prefix="pcsg-lint-") as tmp:
        stage(Path(tmp))
        env = {**os.environ, "PYTHONPATH": tmp}
        cmd = [lint, str(ROOT / "pyproject.toml"), "--no-cache"]
        return subprocess.run(cmd, cwd=tmp, env=env, check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
