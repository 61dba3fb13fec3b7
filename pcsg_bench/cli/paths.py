"""Output paths of the commands: checked before any work, and no empty folder left on failure.

:func:`check_output` refuses, before anything is computed or created, an output that cannot be
written: an empty path, a folder where a file is expected (or the reverse), a path through a
file, a name longer than the file system allows, or a folder that cannot be written.
:func:`new_folders` and :func:`remove_empty` remove the folders a failed command created and
left empty (only empty ones: never anything with content).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from pcsg_bench.cli.common import CLIError

__all__ = ["OUTPUT_MARKERS", "check_output", "new_folders", "output_kind", "remove_empty"]

#: Fallback limits where ``os.pathconf`` cannot tell (POSIX minimums are far lower; these are
#: the Linux and macOS values) [bytes].
NAME_MAX = 255
PATH_MAX = 4096


#: What tells an existing output folder's kind: a file that kind writes at its top level first.
OUTPUT_MARKERS: dict[str, tuple[str, ...]] = {
    "DAgger run": ("dagger.json",),
    "reproduction": ("reproduce.json",),
    "evaluation": ("results.json",),
    "leaderboard report": ("leaderboard.md", "leaderboard.csv"),
    "dataset": ("collection.json", "info.json"),
    "training run": ("train_config.json", "training_state.pt"),
    "RL run": ("rl_env.json", "config.json"),
}
#: Entries that do not make a folder an output: hidden ones (locks, atomic writes' temporaries,
#: a dataset writer's registry — what a run killed before its first real file leaves).
IGNORED_PREFIX = "."


def check_output(
    path: str,
    flag: str = "--out",
    *,
    folder: bool,
    suffix: str | None = None,
    kind: str | None = None,
    existing_ok: bool = False,
    again: str = "--resume",
) -> Path:
    """``path`` as an output that can be written: a folder (``folder``) or a file.

    The one output rule of every command that writes: a symlink that leads out of the folder
    it sits in is refused; an existing output of another kind (another command's folder, or a
    folder of other files) is refused; an existing output of the same kind (or an existing
    file) needs ``existing_ok`` (the command's ``--resume`` or ``--force``, named by
    ``again``).

    Args:
        path: The path given on the command line.
        flag: The flag that gave it (named in messages).
        folder: Whether a folder is expected (it may exist); else a file (it may exist).
        suffix: The file's required suffix (``.json``), if any.
        kind: The folder's output kind (a key of :data:`OUTPUT_MARKERS`); None = a folder of
            files the command names itself (no kind check). Files are always checked.
        existing_ok: The user asked to continue or replace an existing output of this kind.
        again: The flag that sets ``existing_ok`` (``--resume``, ``--force``).

    Raises:
        CLIError: The path cannot be an output (the message says why and what to do).
    """
    if not path.strip():
        raise CLIError(f"{flag} is empty: give a {'folder' if folder else 'file'} path")
    if "\0" in path:
        raise CLIError(f"{flag} holds a NUL character: give a plain path")
    out = Path(path)
    if suffix is not None and out.suffix != suffix:
        raise CLIError(f"{flag} must be a {suffix} file, got {path}")
    _check_name_lengths(out, flag)
    if os.path.exists(out):
        if folder and not os.path.isdir(out):
            raise CLIError(f"{flag} {path} is a file, not a folder: choose another {flag}")
        if not folder and out.is_dir():
            raise CLIError(f"{flag} {path} is a folder, not a file: give a file path")
    _check_symlink(out, flag)
    if folder and kind is not None and out.is_dir():
        _check_folder_kind(out, flag, kind, existing_ok, again)
    if not folder and out.exists() and not existing_ok:
        raise CLIError(
            f"{flag} {path} exists: pass {again} to replace it, or choose another {flag}"
        )
    # A file's folder must take it; a folder (or its first missing parent) is made in the
    # deepest existing one.
    _check_writable(_existing_ancestor(out if folder else out.parent, flag), flag)
    return out


def _check_symlink(out: Path, flag: str) -> None:
    """A symlinked output must stay inside the folder it is in (no writing elsewhere)."""
    if not out.is_symlink():
        return
    real = Path(os.path.realpath(out))
    home = Path(os.path.realpath(out.absolute().parent))
    if home != real and home not in real.parents:
        raise CLIError(
            f"{flag} {out} is a symlink to {real}, outside {home}: give the real path instead"
        )


def output_kind(folder: Path) -> str | None:
    """The kind of output ``folder`` holds (:data:`OUTPUT_MARKERS`), or None."""
    for kind, markers in OUTPUT_MARKERS.items():
        if any((folder / m).exists() for m in markers):
            return kind
    return None


def _a(kind: str) -> str:
    """``kind`` with its indefinite article ("an evaluation", "a dataset", "an RL run")."""
    return f"{'an' if kind[0] in 'aeiouAEIOUR' else 'a'} {kind}"


def _check_folder_kind(out: Path, flag: str, kind: str, existing_ok: bool, again: str) -> None:
    found = output_kind(out)
    if found is None:
        others = [p.name for p in out.iterdir() if not p.name.startswith(IGNORED_PREFIX)]
        if others:
            raise CLIError(
                f"{flag} {out} is not empty and holds no {kind} ({others[0]!r}, ...): choose a "
                f"new or empty folder"
            )
        return
    if found != kind:
        raise CLIError(f"{flag} {out} holds {_a(found)}, not {_a(kind)}: choose another {flag}")
    if not existing_ok:
        raise CLIError(
            f"{flag} {out} already holds {_a(kind)}: pass {again} to "
            f"{'continue' if again == '--resume' else 'replace'} it, or choose another {flag}"
        )


def _existing_ancestor(out: Path, flag: str) -> Path:
    """The deepest existing folder on the way to ``out`` (``out`` itself if it is one)."""
    probe = _existing(out)
    if not os.path.isdir(probe):
        raise CLIError(f"{flag} {out}: {probe} is a file, so no folder can be made in it")
    return probe


def _check_name_lengths(out: Path, flag: str) -> None:
    """Every name on the path, and the whole path, within the file system's limits."""
    anchor = _existing(out)
    name_max = _pathconf(anchor, "PC_NAME_MAX", NAME_MAX)
    for part in out.parts:
        if len(os.fsencode(part)) > name_max:
            raise CLIError(
                f"{flag}: the name {part[:40]!r}... is {len(os.fsencode(part))} bytes, over the "
                f"file system's limit of {name_max}: choose a shorter name"
            )
    path_max = _pathconf(anchor, "PC_PATH_MAX", PATH_MAX)
    if len(os.fsencode(str(out.absolute()))) >= path_max:
        raise CLIError(f"{flag}: the path is over the {path_max}-byte limit: choose a shorter one")


def _existing(path: Path) -> Path:
    """The deepest existing path on the way to ``path`` (``os.path`` says no on any error)."""
    probe = path.absolute()
    while not os.path.exists(probe) and probe != probe.parent:
        probe = probe.parent
    return probe


def _pathconf(path: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(path, name))
    except (OSError, ValueError, AttributeError):  # not POSIX, or no limit reported
        return default


def _check_writable(folder: Path, flag: str) -> None:
    """``folder`` accepts new entries: tried (``os.access`` says yes to root on read-only mounts)."""
    try:
        probe = tempfile.mkdtemp(prefix=".pcsg-bench-write-check-", dir=folder)
    except OSError as exc:
        raise CLIError(
            f"{flag}: cannot write in {folder} ({exc.strerror}): choose a folder you can write"
        ) from None
    os.rmdir(probe)


def new_folders(paths: Sequence[str | os.PathLike]) -> list[Path]:
    """The folders on ``paths`` (each path and its ancestors) that do not exist yet, deepest first.

    Taken before a command runs, so that :func:`remove_empty` can undo an early failure.
    """
    new = []
    for path in paths:
        probe = Path(path).absolute()
        while not os.path.exists(probe) and probe != probe.parent:
            new.append(probe)
            probe = probe.parent
    return new


def remove_empty(folders: Sequence[Path]) -> None:
    """Remove those of ``folders`` (deepest first) that hold no file, with their empty sub-folders.

    A command that failed early (after ``mkdir``, before writing) so leaves nothing behind; a
    folder with any file in it is kept (it may be a resumable partial result). The folders are
    new ones (:func:`new_folders`), so every sub-folder in them is the command's own.
    """
    for folder in folders:
        if not os.path.isdir(folder):
            continue
        for root, _dirs, _files in os.walk(folder, topdown=False):
            _remove_if_empty(Path(root))


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()  # only succeeds on an empty folder
    except (OSError, ValueError):  # not empty, or no valid path at all
        pass
