"""Safe file names from agent names, labels and route ids (pcsg_bench.core.file_names)."""

from __future__ import annotations

import pytest

from pcsg_bench.core.file_names import HASH_CHARS, safe_file_name, safe_id_file_name


@pytest.mark.parametrize("name", ["pcsg", "pcsg_best", "late_fusion-v2", "a.b"])
def test_safe_names_are_kept(name: str) -> None:
    assert safe_file_name(name) == name


def test_a_default_run_label_loses_its_at_sign_and_stays_distinct() -> None:
    safe = safe_file_name("pcsg@best")
    assert "@" not in safe and safe.startswith("pcsg-best-")
    assert safe != safe_file_name("pcsg-best") and safe != safe_file_name("pcsg@last")


def test_a_label_with_separators_and_colons_becomes_one_safe_component() -> None:
    safe = safe_file_name("a/../b:c")
    assert safe.startswith("a-..-b-c-") and len(safe) == len("a-..-b-c-") + HASH_CHARS
    assert not set(safe) & set("/\\:") and safe_file_name("a/../b:d") != safe


def test_route_ids_keep_their_namespace_readable() -> None:
    assert safe_id_file_name("town05-short-like/0003") == "town05-short-like_0003"
    unsafe = safe_id_file_name("../../x")
    assert "/" not in unsafe and not unsafe.startswith(".")
