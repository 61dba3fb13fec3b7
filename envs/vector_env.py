"""``PCSGUrban-v0`` copies as one Gymnasium vector env on the faster backend (``vector_entry_point``).

``gym.make_vec("PCSGUrban-v0", num_envs=K)`` (or with ``vectorization_mode="vector_entry_point"``)
builds :class:`PCSGUrbanVectorEnv`: K ``gym.make("PCSGUrban-v0", **kwargs)`` copies, each wrapped
exactly as ``"sync"`` and ``"async"`` wrap them, stepped in this process
(:class:`~gymnasium.vector.SyncVectorEnv`) or one process each
(:class:`~gymnasium.vector.AsyncVectorEnv`), whichever is faster for the configuration. The same
seed gives the same observations in all three modes: ``reset(seed=s)`` seeds copy ``i`` with
``s + i``, as Gymnasium's vector envs do.

Measured (``benchmarks/vector_speed.py``: 2 copies, the same seeded random actions in every
mode, the ``training`` suite, best of 3 interleaved blocks of 400 vector steps; env steps/s
summed over the copies; a 2-core machine shared with other jobs, three runs):

=================  ======  =======  ==============================
sensors            sync    async    async / sync (three runs)
=================  ======  =======  ==============================
``None``           930     766      0.83, 0.82, 0.94
``"small"``        283     263      0.92, 0.93, 0.82
=================  ======  =======  ==============================

A step is cheaper than handing it to a worker process and back, and with two cores the workers
share them with the stepping process. So the rule (:func:`faster_backend`) picks ``"async"``
only for copies that render sensors (the costly part, which workers do in parallel) when there
is a core for every copy and one for the main process (``cores >= num_envs + 1``); everything
else, this 2-core machine included, steps ``"sync"``. The async side of the rule is reasoning,
not a measurement (no machine with more cores was measured); pass ``backend=`` to override it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv

__all__ = ["BACKENDS", "PCSGUrbanVectorEnv", "VectorChoice", "faster_backend"]

ENV_ID = "PCSGUrban-v0"
BACKENDS = ("auto", "sync", "async")
# Worker processes only pay off when each has a core of its own, beside the stepping process.
MAIN_PROCESS_CORES = 1


@dataclass(frozen=True)
class VectorChoice:
    """What :func:`faster_backend` decided, and why.

    Attributes:
        backend: ``"sync"`` or ``"async"``.
        reason: One line naming the rule that picked it.
    """

    backend: str
    reason: str


def faster_backend(num_envs: int, sensors: str | None, cores: int | None = None) -> VectorChoice:
    """The faster backend for ``num_envs`` copies with sensor preset ``sensors`` (measured rule).

    Args:
        num_envs: Number of env copies.
        sensors: The copies' sensor preset (``None``: measurements only).
        cores: CPU cores available (``None``: those this process may run on).

    Returns:
        The choice and the rule behind it (see the module docstring for the measurements).
    """
    cores = _available_cores() if cores is None else cores
    if num_envs < 2:
        return VectorChoice("sync", "one copy: nothing to run in parallel")
    if sensors is None:
        return VectorChoice("sync", "no sensors: a step is cheaper than a round trip to a worker")
    if cores < num_envs + MAIN_PROCESS_CORES:
        return VectorChoice(
            "sync", f"{cores} cores for {num_envs} workers and the main process: they would share"
        )
    return VectorChoice("async", f"sensors {sensors!r} on {cores} cores: render in parallel")


def _available_cores() -> int:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _make_copy(env_kwargs: dict[str, Any]) -> gym.Env:
    """One copy, made as ``gym.make_vec``'s own ``"sync"`` / ``"async"`` modes make it."""
    return gym.make(ENV_ID, **env_kwargs)


class PCSGUrbanVectorEnv(VectorEnv):
    """``num_envs`` copies of ``PCSGUrban-v0`` stepped together on the faster backend.

    The observation space is the batched ``Dict`` of the single env (``command`` becomes a
    ``MultiDiscrete``, every ``Box`` gains a leading ``num_envs`` axis); rewards, ``terminated``
    and ``truncated`` are arrays of ``num_envs``; ``infos`` is Gymnasium's batched dict (each key
    with a ``_key`` mask). A copy whose route ended is reset on the next ``step()`` (Gymnasium's
    default ``AutoresetMode.NEXT_STEP``: that step returns its first observation, reward 0 and
    no end flags); the single env never sees a step after its end.

    Args:
        num_envs: Number of copies.
        backend: ``"auto"`` (:func:`faster_backend`), ``"sync"`` or ``"async"``.
        autoreset_mode: Gymnasium's autoreset mode for the copies.
        **env_kwargs: ``PCSGUrban-v0`` arguments (``suite``, ``sensors``, ...), the same for every
            copy; ``max_episode_steps`` adds Gymnasium's ``TimeLimit`` as in ``gym.make``.

    Raises:
        ValueError: ``num_envs`` below 1 or an unknown ``backend``.
        TypeError: An unknown ``PCSGUrban-v0`` argument (raised by the first copy).
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        backend: str = "auto",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; valid: {list(BACKENDS)}")
        if backend == "auto":
            self.choice = faster_backend(int(num_envs), env_kwargs.get("sensors"))
        else:
            self.choice = VectorChoice(backend, "asked for")
        backend_cls = SyncVectorEnv if self.choice.backend == "sync" else AsyncVectorEnv
        fns = [partial(_make_copy, dict(env_kwargs)) for _ in range(int(num_envs))]
        self.inner: VectorEnv = backend_cls(fns, autoreset_mode=AutoresetMode(autoreset_mode))
        self.num_envs = self.inner.num_envs
        self.single_observation_space = self.inner.single_observation_space
        self.single_action_space = self.inner.single_action_space
        self.observation_space = self.inner.observation_space
        self.action_space = self.inner.action_space
        self.metadata = dict(self.inner.metadata)
        self.render_mode = self.inner.render_mode

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[dict, dict]:
        """Reset every copy; an integer ``seed`` seeds copy ``i`` with ``seed + i``."""
        return self.inner.reset(seed=seed, options=options)

    def step(self, actions: np.ndarray) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every copy with its row of ``actions`` (shape ``(num_envs, 3)``)."""
        return self.inner.step(actions)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Every copy's frame (with ``render_mode="rgb_array"``)."""
        return self.inner.render()

    def close_extras(self, **kwargs: Any) -> None:
        """Close the copies (and the worker processes of the async backend)."""
        self.inner.close(**kwargs)

    def __repr__(self) -> str:
        return f"PCSGUrbanVectorEnv(num_envs={self.num_envs}, backend={self.choice.backend!r})"
