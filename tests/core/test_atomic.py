"""Tests of the one atomic writer (pcsg_bench.core.atomic)."""

from __future__ import annotations

import json
import os
import stat

import pytest

from pcsg_bench.core import atomic
from pcsg_bench.core.atomic import (
    atomic_create,
    atomic_write,
    atomic_write_bytes,
    new_token,
    temp_path,
    temp_token,
    write_json_atomic,
)


@pytest.fixture
def umask():
    """Set the process umask for one test, restoring the previous one afterwards."""
    previous = os.umask(0o022)
    os.umask(previous)
    yield os.umask
    os.umask(previous)


def mode_of(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


WRITERS = {
    "atomic_write": lambda p: atomic_write(p, lambda f: f.write(b"x"), "wb"),
    "atomic_write_text": lambda p: atomic_write(p, lambda f: f.write("x"), "w"),
    "atomic_write_token": lambda p: atomic_write(p, lambda f: f.write(b"x"), token=new_token()),
    "atomic_write_bytes": lambda p: atomic_write_bytes(p, b"x"),
    "write_json_atomic": lambda p: write_json_atomic(p, {"x": 1}),
    "atomic_create": lambda p: atomic_create(p, b"x"),
}


@pytest.mark.parametrize("writer", sorted(WRITERS))
@pytest.mark.parametrize(("mask", "expected"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_files_are_created_0666_less_the_umask(tmp_path, umask, writer, mask, expected):
    umask(mask)
    path = tmp_path / "f"
    WRITERS[writer](path)
    assert mode_of(path) == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_content_round_trips(tmp_path):
    data = bytes(range(256)) * 3
    assert atomic_write_bytes(tmp_path / "a" / "b.bin", data) == tmp_path / "a" / "b.bin"
    assert (tmp_path / "a" / "b.bin").read_bytes() == data  # the parent folder was created
    text = "Ünïcode ✓\nline two\r\n"
    atomic_write(tmp_path / "t.txt", lambda f: f.write(text), "w")
    assert (tmp_path / "t.txt").read_bytes() == text.encode("utf-8")  # UTF-8, no translation
    doc = {"b": [1.5, None], "a": "é"}
    write_json_atomic(tmp_path / "d.json", doc, indent=2)
    raw = (tmp_path / "d.json").read_text(encoding="utf-8")
    assert json.loads(raw) == doc and raw.endswith("\n") and raw.index('"a"') < raw.index('"b"')
    atomic_write_bytes(tmp_path / "a" / "b.bin", b"new")  # replaces an existing file
    assert (tmp_path / "a" / "b.bin").read_bytes() == b"new"


def test_no_temporary_is_left_after_an_exception(tmp_path):
    path = tmp_path / "f.json"
    atomic_write_bytes(path, b"old")

    def half_then_fail(f):
        f.write(b"partial")
        raise RuntimeError("disk on fire")

    def interrupted(f):
        f.write(b"partial")
        raise KeyboardInterrupt

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(path, half_then_fail)
    with pytest.raises(KeyboardInterrupt):  # BaseException too: Ctrl-C mid-write
        atomic_write(path, interrupted, token=new_token())
    with pytest.raises(ValueError):
        write_json_atomic(path, {"x": float("nan")})
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.json"]


def test_a_failed_rename_leaves_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "f"

    def refuse(src, dst):
        raise PermissionError("no")

    monkeypatch.setattr(atomic.os, "replace", refuse)
    with pytest.raises(PermissionError):
        atomic_write_bytes(path, b"x")
    assert list(tmp_path.iterdir()) == []


def test_the_file_and_its_folder_are_fsynced(tmp_path, monkeypatch):
    synced: list[str] = []
    real_fsync = os.fsync

    def spy(fd: int) -> None:
        synced.append("dir" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", spy)
    atomic_write_bytes(tmp_path / "f", b"x")
    assert synced == ["file", "dir"]  # the content first, then the rename
    synced.clear()
    assert atomic_create(tmp_path / "g", b"y") is True
    assert synced == ["file", "dir"]


def test_temporary_names_carry_their_owner_token(tmp_path):
    token = new_token()
    tmp = temp_path(tmp_path / "info.json", token)
    assert tmp == tmp_path / f".info.json.{token}.tmp"
    assert temp_token(tmp.name) == token
    assert temp_token("info.json") is None
    assert temp_token(".info.json.nothex.tmp") is None
    assert new_token() != token and len(token) == 32


def test_a_temporary_of_the_same_name_is_never_overwritten(tmp_path):
    token = new_token()
    other = temp_path(tmp_path / "f", token)
    other.write_bytes(b"someone else's")
    with pytest.raises(FileExistsError):
        atomic_write(tmp_path / "f", lambda f: f.write(b"x"), token=token)
    assert other.read_bytes() == b"someone else's"
    assert not (tmp_path / "f").exists()


def test_atomic_create_never_overwrites(tmp_path):
    path = tmp_path / "collection.json"
    assert atomic_create(path, b"first", new_token()) is True
    assert atomic_create(path, b"second", new_token()) is False
    assert path.read_bytes() == b"first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["collection.json"]
