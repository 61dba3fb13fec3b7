"""``pcsg-bench train --ddp N``: N local training processes, as ``torchrun --standalone`` starts.

:func:`launch_local` starts ``N`` processes with ``torch.multiprocessing.start_processes``
(spawn), each with torchrun's environment (:data:`~pcsg_bench.agents.distributed.RANK_ENV`:
``MASTER_ADDR=127.0.0.1``, a free ``MASTER_PORT``, ``RANK = LOCAL_RANK`` = its index,
``WORLD_SIZE = N``), so a rank runs the same code whichever launcher started it. torch's
``join`` ends the other processes as soon as one fails (none waits forever in a collective), and
the failure is raised in the launching process as the child's own exception (a ``ValueError``
stays a ``ValueError``, which the CLI prints as one line), re-created from what the child saved.
"""

from __future__ import annotations

import logging
import os
import pickle
import socket
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch.multiprocessing as mp
from torch.multiprocessing.spawn import ProcessException

__all__ = ["free_port", "launch_local"]

log = logging.getLogger(__name__)

#: The address of a local run's rendezvous.
LOCAL_ADDR = "127.0.0.1"
#: Pattern of the file in which a failed child leaves its exception.
_ERROR_FILE = "rank{}.error"


def free_port() -> int:
    """A TCP port free on the loopback now (the OS picks it; a race is possible but rare)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOCAL_ADDR, 0))
        return int(s.getsockname()[1])


def launch_local(fn: Callable[..., Any], nprocs: int, args: tuple = ()) -> None:
    """Run ``fn(*args)`` in ``nprocs`` processes that form one torchrun-like world.

    Args:
        fn: A module-level function (it is pickled by name into spawned processes).
        nprocs: Processes [-] (>= 1).
        args: Its picklable arguments.

    Raises:
        ValueError: ``nprocs`` < 1.
        BaseException: The exception of the first process that failed (or a RuntimeError
            naming a process that died without one, e.g. killed).
    """
    if isinstance(nprocs, bool) or not isinstance(nprocs, int) or nprocs < 1:
        raise ValueError(f"the number of DDP processes must be an integer >= 1, got {nprocs!r}")
    with tempfile.TemporaryDirectory(prefix="pcsg-ddp-") as errors:
        env = {
            "MASTER_ADDR": LOCAL_ADDR,
            "MASTER_PORT": str(free_port()),
            "WORLD_SIZE": str(nprocs),
            "LOCAL_WORLD_SIZE": str(nprocs),
        }
        try:
            mp.start_processes(
                _child, args=(env, fn, args, errors), nprocs=nprocs, start_method="spawn"
            )
        except ProcessException as e:
            raise _first_error(Path(errors), e) from None


def _child(
    index: int, env: dict[str, str], fn: Callable[..., Any], args: tuple, errors: str
) -> None:
    """One spawned process: torchrun's environment, then ``fn``; its exception saved on failure."""
    os.environ.update({**env, "RANK": str(index), "LOCAL_RANK": str(index)})
    try:
        fn(*args)
    except BaseException as e:
        _save_error(Path(errors) / _ERROR_FILE.format(index), e)
        raise


def _save_error(path: Path, error: BaseException) -> None:
    try:
        blob = pickle.dumps(error)
        pickle.loads(blob)  # some exceptions pickle but cannot be re-created
    except Exception:
        blob = pickle.dumps(RuntimeError(f"{type(error).__name__}: {error}"))
    path.write_bytes(pickle.dumps((time.time(), blob)))


def _first_error(errors: Path, failure: ProcessException) -> BaseException:
    """The exception a child saved first (a rank's own error, not its peers' broken pipes)."""
    saved = []
    for path in errors.glob(_ERROR_FILE.format("*")):
        stamp, blob = pickle.loads(path.read_bytes())
        saved.append((stamp, path.name, blob))
    if not saved:
        return RuntimeError(f"DDP process {failure.error_index} failed: {failure}")
    _, name, blob = min(saved)
    error = pickle.loads(blob)
    log.debug(f"DDP {name.split('.')[0]} failed first: {error!r}")
    return error
