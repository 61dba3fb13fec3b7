"""The architecture holds: layers only import downward (import-linter contracts), and the module
paths of release 0.1 still resolve to the moved modules."""

import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_linter_contracts_are_kept():
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "lint_imports.py")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "0 broken" in run.stdout


@pytest.mark.parametrize(
    ("old", "new", "name"),
    [
        ("pcsg_bench.envs.town", "pcsg_bench.envs.road.town", "build_town"),
        ("pcsg_bench.envs.towns", "pcsg_bench.envs.road.towns", "register_town"),
        ("pcsg_bench.envs.suite_files", "pcsg_bench.envs.suites.files", "save_suite"),
        ("pcsg_bench.envs.suite_generation", "pcsg_bench.envs.suites.generation", "generate_suite"),
        ("pcsg_bench.envs.frame", "pcsg_bench.envs.road.frame", "world_to_ego"),
    ],
)
def test_a_moved_module_is_the_new_one_under_its_old_name(old, new, name):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
        moved = importlib.import_module(old)
    module = importlib.import_module(new)
    assert moved is module and getattr(moved, name) is getattr(module, name)
    assert module.__spec__.name == new


def test_the_public_names_are_importable_from_envs():
    import pcsg_bench.envs as envs
    from pcsg_bench.envs.road.town import build_town
    from pcsg_bench.envs.suites import register_suite

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert envs.build_town is build_town and envs.register_suite is register_suite
        for name in envs.__all__:
            assert getattr(envs, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = envs.nope


def test_test_file_names_are_unique():
    # tests/ has no __init__.py files: pytest imports each test file by its basename, and a
    # second file of the same name fails the whole collection ("import file mismatch").
    names = [p.name for p in (ROOT / "tests").rglob("test_*.py")]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
