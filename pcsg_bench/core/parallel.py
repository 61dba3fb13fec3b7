"""Running independent tasks in parallel: a local process pool, or a Ray cluster.

``collect`` and ``evaluate`` hand their episodes (one route run, one recorded episode) to a
:class:`TaskRunner` and write what comes back themselves, in the calling process: a task never
writes into the output folder, so a task that dies takes nothing with it, and both backends give
the same files. What a task returns depends only on its input (its env is seeded from it), so
the results are the same whatever the backend, the number of workers or the order they finish in.

Backends (:class:`ParallelConfig`):

* ``local``: a ``multiprocessing`` pool of ``workers`` processes, or the calling process itself
  with one worker. The workers start from a fork server on Linux (spawned elsewhere), never
  forked from the caller: a caller that has run torch (DAgger trains between two collections)
  holds OpenMP threads, and a process forked from it deadlocks in its first torch operation.
* ``ray``: one Ray task per item, ``num_cpus=1``, at most ``workers`` in flight (by default as
  many as the cluster has CPUs). ``ray_address``
  (``auto``, ``HOST:PORT``, ``ray://HOST:10001``) connects to a running cluster; without it the
  ``RAY_ADDRESS`` environment variable is honoured, else a new local Ray instance with ``workers``
  CPUs starts for the run and stops after it (even where a ``ray start`` cluster runs: name it
  with ``auto`` to use it). In a process where Ray is already initialised
  (a user's script, a Ray job), that session is used as it is. A task whose worker process dies
  (killed, out of memory, node lost) is run again by Ray, up to ``max_retries`` times; an
  exception raised by the task itself is not retried (it would fail again the same way) and
  reaches the caller. Every node must run the same pcsg-bench as the driver: a task refuses to
  run on a node of another benchmark version.

Ray is an optional dependency (``pip install "pcsg-bench[ray]"``); it is imported only by the
``ray`` backend.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["BACKENDS", "RAY_INSTALL_HINT", "ParallelConfig", "TaskRunner", "import_ray"]

T = TypeVar("T")
R = TypeVar("R")

BACKENDS = ("local", "ray")
"""The places tasks can run (``--backend``)."""

RAY_INSTALL_HINT = 'install it with: pip install "pcsg-bench[ray]"'

_END = object()  # the end of the items, for next()


@dataclass(frozen=True)
class ParallelConfig:
    """Where and how many tasks run at once.

    Attributes:
        backend: ``local`` (processes on this machine) or ``ray`` (tasks on a Ray cluster).
        workers: Tasks run at once [-]: local pool processes, or Ray tasks in flight; None: 1
            locally, every CPU of the Ray cluster (a local Ray instance: of this machine).
        ray_address: Ray cluster to connect to (``auto``, ``HOST:PORT``); None: ``RAY_ADDRESS``
            if set, else a local Ray instance for the call.
        max_retries: Times Ray runs a task again after its worker process died [-].
        task_name: Name of the Ray tasks (shown by ``ray list tasks`` and the dashboard).
    """

    backend: str = "local"
    workers: int | None = None
    ray_address: str | None = None
    max_retries: int = 3
    task_name: str = "pcsg-bench"

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {self.max_retries}")
        if self.ray_address is not None and self.backend != "ray":
            raise ValueError("a Ray address needs the ray backend (--backend ray)")


def _worker_context(initializer: Callable[..., None] | None) -> Any:
    """The multiprocessing context of local workers: a fork server on Linux, else spawn.

    The fork server imports torch and the initializer's module once (the first pool of the
    process starts it); each worker is then a cheap fork of that clean, single-threaded server.
    """
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    preload = ["torch"] + ([initializer.__module__] if initializer is not None else [])
    ctx.set_forkserver_preload(preload)  # no effect once this process's server runs
    return ctx


class TaskRunner:
    """Runs tasks on the configured backend; one pool or Ray session for its whole ``with``.

    Args:
        config: Backend and worker count.
        initializer: Module-level function run in a worker before its tasks, with
            ``initargs``: once per pool process, before every task on Ray (Ray reuses its
            worker processes, so it should keep what it builds when called again with the same
            arguments). With one local worker it runs once, in this process.
        initargs: Its arguments.

    Raises:
        ImportError: On entering, the ray backend without Ray installed (the message says how
            to install it).
    """

    def __init__(
        self,
        config: ParallelConfig,
        initializer: Callable[..., None] | None = None,
        initargs: tuple = (),
    ) -> None:
        self.config = config
        self.initializer = initializer
        self.initargs = initargs
        self._stack = ExitStack()
        self._pool: Any = None
        self._ray: Any = None
        self._pending: list[Any] = []
        #: Tasks run at once: ``config.workers``, or its default (known once entered).
        self.workers = config.workers or 1

    def __enter__(self) -> TaskRunner:
        config = self.config
        with ExitStack() as stack:
            if config.backend == "ray":
                self._ray = stack.enter_context(_ray_session(config))
                stack.callback(self._cancel_pending)
                cpus = int(self._ray.cluster_resources().get("CPU", 1))
                self.workers = config.workers or max(cpus, 1)
            elif self.workers > 1:
                ctx = _worker_context(self.initializer)
                self._pool = ctx.Pool(self.workers, self.initializer, self.initargs)
                stack.callback(self._pool.join)
                stack.callback(self._pool.terminate)
            elif self.initializer is not None:
                self.initializer(*self.initargs)
            self._stack = stack.pop_all()
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop the tasks still running (pool terminated, Ray tasks cancelled)."""
        self._stack.close()

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        """``fn(item)`` of every item, yielded as the tasks finish (in any order).

        ``fn`` must be a module-level function (it is sent to other processes).
        """
        if self._ray is not None:
            return self._ray_results(fn, items)
        if self._pool is not None:
            return self._pool.imap_unordered(fn, items)
        return map(fn, items)

    def _ray_results(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        """Submit ``items`` as Ray tasks, ``workers`` at a time; yield results as they finish."""
        from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION

        ray, config = self._ray, self.config
        remote = ray.remote(_ray_task).options(
            num_cpus=1,
            max_retries=config.max_retries,
            retry_exceptions=False,
            name=config.task_name,
        )
        # Shared arguments go to the object store once, not once per task.
        shared = [ray.put(fn), ray.put(self.initializer), ray.put(self.initargs)]
        queue = iter(items)
        try:
            while True:
                while len(self._pending) < self.workers:
                    item = next(queue, _END)
                    if item is _END:
                        break
                    self._pending.append(remote.remote(*shared, BENCHMARK_VERSION, item))
                if not self._pending:
                    return
                done, self._pending = ray.wait(self._pending, num_returns=1)
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayTaskError as e:
                    # The task's own exception, as it would be raised locally (its remote
                    # traceback stays attached as the cause); Ray's own if it could not
                    # carry the exception back.
                    if e.cause is None:
                        raise
                    raise e.cause from e
                yield result
        finally:
            self._cancel_pending()

    def _cancel_pending(self) -> None:
        for ref in self._pending:
            self._ray.cancel(ref, force=True)
        self._pending = []


def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        ImportError: Ray is not installed (the message says how to install it).
    """
    try:
        import ray
    except ImportError as e:
        raise ImportError(
            f"the ray backend needs Ray, which is not installed; {RAY_INSTALL_HINT}"
        ) from e
    return ray


@contextmanager
def _ray_session(config: ParallelConfig) -> Iterator[Any]:
    """Ray, initialised for the session (and shut down after it) unless it already was."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    options: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING}
    if config.ray_address is not None:
        options["address"] = config.ray_address
    elif not os.environ.get("RAY_ADDRESS"):
        # "local": a new instance even where a `ray start` cluster runs (Ray would join that
        # one without an address), with one CPU per worker (Ray's default: every CPU here).
        options.update(address="local", num_cpus=config.workers)
    ray.init(**options)
    try:
        yield ray
    finally:
        ray.shutdown()


def _ray_task(
    fn: Callable[[T], R],
    initializer: Callable[..., None] | None,
    initargs: tuple,
    benchmark_version: int,
    item: T,
) -> R:
    """What one Ray task runs: check the worker's pcsg-bench, initialise, ``fn(item)``."""
    from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION

    if BENCHMARK_VERSION != benchmark_version:
        import socket

        raise RuntimeError(
            f"Ray worker on {socket.gethostname()} runs pcsg-bench benchmark version "
            f"{BENCHMARK_VERSION}, the driver {benchmark_version}: install the same pcsg-bench "
            "on every node"
        )
    if initializer is not None:
        initializer(*initargs)
    return fn(item)
