"""On-disk layout of a dataset directory, writer locks, and the episode ``.npz`` encoding.

Layout (format version 3; version 2 had no ``rewards`` setting, version 1 no ``extra_labels``)::

    DIR/collection.json              fixed parameters of the collection (env id, sensor preset,
                                     fps, feature schema, expert version, config); written once,
                                     when the directory is created, and checked on every reopen
    DIR/info.json                    the index: schema, towns, routes, seeds, per-episode metadata,
                                     totals (written by ``finalize``/``rebuild_info``)
    DIR/stats.json                   training statistics (same writers)
    DIR/episodes/<id>.npz            one recorded episode: one ``<feature>.npy`` member per feature
                                     (frames along axis 0) plus ``__meta__.npy``, the episode's
                                     metadata as UTF-8 JSON bytes
    DIR/episodes/<id>.dropped.json   an episode recorded but skipped (``drop_infractions``)
    DIR/.writers/<token>.lock        one per live writer process (holds an advisory lock)

Why the metadata lives inside the ``.npz``: an episode then becomes complete in exactly one
``rename``; there is no window in which data exists without its metadata or the reverse, so a
``kill -9`` at any instant leaves every episode either complete or absent, and the index can
always be rebuilt from the ``episodes/`` folder alone.

Every file is written with :func:`pcsg_bench.core.atomic.atomic_write` (or ``atomic_create``):
to a temporary name ``.<name>.<token>.tmp`` in the same folder, flushed and fsync'ed, then renamed
over the final name with :func:`os.replace` (atomic on POSIX and Windows), and the folder is
fsync'ed. The token names the writer process that owns the temporary file, so a writer opening
the dataset removes only temporaries whose owner is dead (its lock file is gone or its lock can be
taken) and never those of a live worker writing beside it.

Episode files are byte-deterministic: the zip members carry a fixed timestamp (``np.savez`` stamps
the wall clock), so the same episode recorded twice gives the same bytes. The files are ordinary
``.npz`` archives (deflate-compressed, no pickle) that ``numpy.load`` reads as well.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import IO

import numpy as np

# Re-exported: the temporary-file naming and atomic create lived here before core/atomic.py
# became the one atomic writer (the dataset modules and tests import them from here).
from pcsg_bench.core.atomic import (  # noqa: F401
    atomic_create,
    fsync_dir,
    new_token,
    temp_path,
    temp_token,
)

try:  # POSIX advisory locks tell a live writer's temporaries from a crashed one's.
    import fcntl
except ImportError:  # pragma: no cover - Windows: stale temporaries are removed by finalize only
    fcntl = None  # type: ignore[assignment]

FORMAT_NAME = "pcsg-bench-dataset"
#: Version 2 added the optional extra labels (``collection.json``/``info.json`` ``extra_labels``)
#: and the ``nan_rows`` feature option; version 3 the reward features ``action`` and ``reward``
#: (``rewards``). Datasets of versions 1 and 2 (without them) are still read.
FORMAT_VERSION = 3

COLLECTION_FILE = "collection.json"
INFO_FILE = "info.json"
STATS_FILE = "stats.json"
EPISODES_DIR = "episodes"
WRITERS_DIR = ".writers"
EPISODE_SUFFIX = ".npz"
DROPPED_SUFFIX = ".dropped.json"
META_MEMBER = "__meta__"

#: Episode ids are file names: letters, digits, ``_`` and ``-`` (no dots, so names never clash
#: with the ``.dropped.json`` and ``.tmp`` suffixes), starting with a letter or digit.
EPISODE_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,127}")

# Fixed zip member timestamp (the zip epoch) so identical episodes give identical bytes.
_ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)


class DatasetError(ValueError):
    """A dataset directory or file is missing, corrupt, truncated or inconsistent.

    The message always names the offending file or directory.

    Raised inside a PyTorch ``DataLoader`` worker, the error reaches the main process as a new
    ``DatasetError`` built with ``message=`` set to "Caught ... Original Traceback ..." (torch
    rebuilds exceptions that have a ``message`` attribute that way); the constructor then keeps
    only the original message, so a corrupt episode reads as one line naming its file instead
    of a traceback embedded in the message.
    """

    def __init__(self, *args: object, message: str | None = None) -> None:
        if message is not None:
            args = (_original_message(type(self), message),)
        super().__init__(*args)

    @property
    def message(self) -> str:
        """The error message."""
        return str(self)


def _original_message(cls: type, wrapped: str) -> str:
    """The message of the ``cls`` exception at the end of a formatted traceback ``wrapped``."""
    marker = f"{cls.__module__}.{cls.__qualname__}: "
    at = wrapped.rfind(marker)
    return wrapped if at < 0 else wrapped[at + len(marker) :].rstrip("\n")


def check_episode_id(episode_id: str) -> str:
    """Return ``episode_id`` if it is a valid episode id, else raise ValueError."""
    if not isinstance(episode_id, str) or not EPISODE_ID_RE.fullmatch(episode_id):
        raise ValueError(
            f"invalid episode id {episode_id!r}: use 1-128 letters, digits, '_' or '-', "
            f"starting with a letter or digit"
        )
    return episode_id


def episode_path(root: Path, episode_id: str) -> Path:
    """Path of an episode's ``.npz`` file."""
    return Path(root) / EPISODES_DIR / f"{episode_id}{EPISODE_SUFFIX}"


def resolve_episode_file(root: str | os.PathLike, entry: Mapping) -> Path:
    """The episode file of an ``info.json`` episode entry, checked to lie inside the dataset.

    ``info.json`` is data, so its ``file`` entries are not trusted: an absolute path, a ``..``
    step or a symlink leading out of ``root`` would make training read another dataset's (or
    any) file.

    Args:
        root: The dataset directory.
        entry: An element of ``info.json``'s ``episodes`` list (``id`` and ``file``).

    Returns:
        ``root / file`` (not resolved, so messages show the dataset's own path).

    Raises:
        DatasetError: Naming ``info.json``, the episode id and the entry when the path is not
            a relative path that resolves inside ``root``.
    """
    root = Path(root)
    rel = entry.get("file") if isinstance(entry, Mapping) else None
    eid = entry.get("id") if isinstance(entry, Mapping) else None
    where = f"{root / INFO_FILE}: episode {eid!r} has file {rel!r}"
    if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel:
        raise DatasetError(f"{where}; expected a relative path like 'episodes/<id>.npz'")
    parts = PurePosixPath(rel)
    if parts.is_absolute() or PureWindowsPath(rel).drive or ".." in parts.parts:
        raise DatasetError(f"{where}, which leads outside the dataset (absolute or '..')")
    path = root / parts
    real_root = root.resolve()
    real = path.resolve()
    if real != real_root and real_root not in real.parents:
        raise DatasetError(f"{where}, which resolves to {real}, outside the dataset (a symlink?)")
    return path


def dropped_path(root: Path, episode_id: str) -> Path:
    """Path of a dropped episode's metadata record."""
    return Path(root) / EPISODES_DIR / f"{episode_id}{DROPPED_SUFFIX}"


def json_bytes(obj: object) -> bytes:
    """Canonical JSON encoding: sorted keys, fixed indent, strict (no NaN), trailing newline."""
    return (
        json.dumps(obj, sort_keys=True, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    ).encode("utf-8")


def to_jsonable(obj: object, what: str) -> object:
    """Plain-JSON copy of ``obj`` (NumPy scalars/arrays and tuples converted).

    Raises:
        ValueError: Naming ``what`` if ``obj`` holds something JSON cannot store (an object,
            NaN or infinity, a non-string key).
    """

    def default(o: object) -> object:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(f"{type(o).__name__} is not JSON-serialisable")

    try:
        return json.loads(json.dumps(obj, default=default, allow_nan=False, sort_keys=True))
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{what} must be plain JSON data (no NaN/inf, string keys): {exc}"
        ) from exc


def read_json(path: Path, what: str) -> dict:
    """Load a JSON object from ``path``.

    Raises:
        FileNotFoundError: If the file does not exist.
        DatasetError: Naming the file if it is not valid JSON or not an object.
    """
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"cannot read {what} {path}: {exc}") from exc
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DatasetError(f"corrupt {what} {path}: invalid JSON ({exc})") from exc
    if not isinstance(doc, dict):
        raise DatasetError(f"corrupt {what} {path}: expected a JSON object")
    return doc


def write_episode_npz(fh: IO[bytes], arrays: Mapping[str, np.ndarray], meta_doc: dict) -> None:
    """Encode an episode as a deterministic compressed ``.npz`` into an open binary file.

    Args:
        fh: Seekable binary file opened for writing.
        arrays: Feature name -> array, written in this order.
        meta_doc: The episode's metadata document, stored as the ``__meta__`` member.
    """
    meta = np.frombuffer(json_bytes(meta_doc), dtype=np.uint8)
    members = [*arrays.items(), (META_MEMBER, meta)]
    with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for key, arr in members:
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with zf.open(info, mode="w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.ascontiguousarray(arr), allow_pickle=False)


# Everything a damaged zip/npy stream can raise while being decoded.
_DECODE_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, KeyError, OSError)


def _read_member(zf: zipfile.ZipFile, name: str) -> np.ndarray:
    with zf.open(name) as fh:
        arr = np.lib.format.read_array(fh, allow_pickle=False)
        # Reading to the end makes zipfile verify the member's CRC-32.
        if fh.read(1):
            raise ValueError(f"member {name} has trailing bytes after the array")
    return arr


def read_episode(
    path: str | os.PathLike, features: list[str] | None = None
) -> dict[str, np.ndarray]:
    """Load an episode's arrays, bit-identical to what was written.

    Args:
        path: The episode's ``.npz`` file.
        features: Only load these features (default: all of them).

    Returns:
        Feature name -> array with the frames along axis 0, in the order they were written.

    Raises:
        FileNotFoundError: If the file does not exist.
        DatasetError: Naming the file if it is truncated or corrupt (bad zip structure, CRC
            mismatch, invalid array header) or lacks a requested feature.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"episode file not found: {path}")
    try:
        with zipfile.ZipFile(path) as zf:
            names = [n[: -len(".npy")] for n in zf.namelist() if n.endswith(".npy")]
            wanted = [n for n in names if n != META_MEMBER] if features is None else features
            missing = sorted(set(wanted) - set(names))
            if missing:
                raise DatasetError(f"episode file {path} lacks feature(s) {missing}")
            return {name: _read_member(zf, f"{name}.npy") for name in wanted}
    except DatasetError:
        raise
    except _DECODE_ERRORS as exc:
        raise DatasetError(f"corrupt episode file {path}: {type(exc).__name__}: {exc}") from exc


def read_episode_record(path: str | os.PathLike) -> dict:
    """Load an episode's metadata document without decoding its arrays.

    Only the zip directory (at the end of the file, so truncation is always detected) and the
    small ``__meta__`` member are read.

    Returns:
        ``{"format_version", "episode_id", "meta": {...}, "stats": {...}}``.

    Raises:
        FileNotFoundError: If the file does not exist.
        DatasetError: Naming the file if it is truncated, corrupt or has no valid metadata.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"episode file not found: {path}")
    try:
        with zipfile.ZipFile(path) as zf:
            raw = _read_member(zf, f"{META_MEMBER}.npy")
    except _DECODE_ERRORS as exc:
        raise DatasetError(f"corrupt episode file {path}: {type(exc).__name__}: {exc}") from exc
    try:
        doc = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"corrupt episode file {path}: invalid metadata ({exc})") from exc
    if not isinstance(doc, dict) or not {"episode_id", "meta", "stats"} <= set(doc):
        raise DatasetError(f"corrupt episode file {path}: metadata lacks episode_id/meta/stats")
    if doc["episode_id"] != path.name[: -len(EPISODE_SUFFIX)]:
        raise DatasetError(
            f"episode file {path} holds episode {doc['episode_id']!r}; was it renamed?"
        )
    return doc


class WriterLock:
    """An advisory lock held for a writer process's lifetime, named by its token.

    The lock file is created under a pending name, locked, then renamed into place, so a
    ``<token>.lock`` file is never visible unlocked while its owner lives. The operating system
    releases the lock when the owner dies (``kill -9`` included), which is how other writers tell
    a crashed writer's temporaries from a live one's.
    """

    def __init__(self, writers_dir: Path) -> None:
        self.pid = os.getpid()
        self._fd: int | None = None
        self._path: Path | None = None
        writers_dir.mkdir(parents=True, exist_ok=True)
        for _ in range(8):
            self.token = new_token()
            if fcntl is None:  # pragma: no cover
                return
            pending = writers_dir / f"{self.token}.pending"
            fd = os.open(pending, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            try:
                # A concurrent cleaner may grab or remove the pending file in the instant
                # between creation and locking; then it is simply retried with a new token.
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                final = writers_dir / f"{self.token}.lock"
                os.replace(pending, final)
            except (BlockingIOError, FileNotFoundError):
                os.close(fd)
                continue
            self._fd, self._path = fd, final
            return
        raise OSError(f"could not create a writer lock in {writers_dir}")  # pragma: no cover

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        if self._fd is None:
            return
        if self.pid == os.getpid() and self._path is not None:
            try:
                self._path.unlink()
            except FileNotFoundError:
                pass
        os.close(self._fd)
        self._fd = None

    def __del__(self) -> None:
        # A writer dropped without close() must not leave a lock that looks alive (it could not,
        # once the process exits, but a long-lived process would hold it for nothing).
        try:
            self.release()
        except OSError:  # pragma: no cover - interpreter shutdown
            pass


def _owner_dead(lock_file: Path) -> bool:
    """True if no live process holds ``lock_file`` (removing it then); False if one does."""
    if fcntl is None:  # pragma: no cover
        return False
    try:
        fd = os.open(lock_file, os.O_RDWR)
    except FileNotFoundError:
        return True
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        try:
            lock_file.unlink()
        except FileNotFoundError:
            pass
        return True
    finally:
        os.close(fd)


def remove_stale_temporaries(root: Path) -> list[Path]:
    """Delete the temporary files and lock files that crashed writers left behind.

    Safe while other writers are running: a temporary is removed only when its owner is dead
    (its lock file is gone, or its lock can be taken). Without ``fcntl`` (Windows) ownership
    cannot be told and nothing is removed; leftover temporaries are then harmless clutter, never
    mistaken for episodes.

    Args:
        root: The dataset directory.

    Returns:
        The removed temporary files (lock files not included), sorted.
    """
    root = Path(root)
    writers = root / WRITERS_DIR
    removed: list[Path] = []
    if fcntl is None:  # pragma: no cover
        return removed
    if writers.is_dir():
        for f in sorted(writers.iterdir()):
            if f.suffix in (".lock", ".pending"):
                _owner_dead(f)
    for folder in (root, root / EPISODES_DIR):
        if not folder.is_dir():
            continue
        for f in sorted(folder.iterdir()):
            token = temp_token(f.name)
            if token is None or not _owner_dead(writers / f"{token}.lock"):
                continue
            try:
                f.unlink()
                removed.append(f)
            except FileNotFoundError:
                pass
    return removed
