"""Run one agent on one route of ``PCSGUrban-v0``: the loop shared by ``drive``, ``collect`` and
``evaluate``."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pcsg_bench.agents.base import Agent

__all__ = ["EpisodeResult", "run_episode"]


@dataclass
class EpisodeResult:
    """What one route produced.

    Attributes:
        route_id: The route.
        seed: The reset seed.
        summary: The criteria summary at the end (status, RC, infractions, distances).
        events: Every event of the route, in order.
        steps: Env steps taken.
        duration_game: Simulated time [s].
        duration_system: Wall-clock time [s].
        error: The agent's exception text if it raised (the route is then failed).
    """

    route_id: str
    seed: int
    summary: dict
    events: list[dict] = field(default_factory=list)
    steps: int = 0
    duration_game: float = 0.0
    duration_system: float = 0.0
    error: str | None = None


def run_episode(
    env: Any,
    agent: Agent,
    seed: int,
    route: int | str | None = None,
    on_step: Callable[[Any, dict, dict], None] | None = None,
    *,
    on_action: Callable[[Any, dict, np.ndarray], np.ndarray] | None = None,
    reraise: bool = False,
) -> EpisodeResult:
    """Reset ``env`` on a route and drive it with ``agent`` until the route ends.

    Args:
        env: A ``PCSGUrban-v0`` env (wrapped or not).
        agent: The agent; privileged agents are bound to the unwrapped env after the reset.
        seed: Reset seed (route draw and world).
        route: Route id or index (default: drawn from the seed).
        on_step: Called after the reset and after every step with ``(env, obs, info)``
            (videos, recorders).
        on_action: Called before every step with ``(env, obs, action)``, ``action`` the agent's
            output as float32; what it returns is the action stepped (the recorder records the
            frame the agent saw with its clean control here, then adds DART noise).
        reraise: Let an exception of the agent or a callback propagate instead of recording it
            (data collection must not keep a failed episode).

    Returns:
        The episode's result. Unless ``reraise``, an exception raised by the agent ends the
        route as failed; it is recorded in ``error`` and does not propagate.
    """
    t0 = time.perf_counter()
    options = {"route": route} if route is not None else None
    obs, info = env.reset(seed=seed, options=options)
    base = env.unwrapped
    events: list[dict] = []
    steps = 0
    error = None
    try:
        if agent.privileged:
            agent.bind(base)
        agent.reset(base.route.public_info())
        if on_step is not None:
            on_step(env, obs, info)
        while True:
            action = np.asarray(agent.act(obs), dtype=np.float32)
            if on_action is not None:
                action = on_action(env, obs, action)
            obs, _reward, terminated, truncated, info = env.step(action)
            steps += 1
            events += info["events"]
            if on_step is not None:
                on_step(env, obs, info)
            if terminated or truncated:
                break
    except Exception as exc:  # the agent (or a callback) failed: record it, keep evaluating
        if reraise:
            raise
        error = f"{type(exc).__name__}: {exc}"
    summary = base.criteria.summary()
    return EpisodeResult(
        route_id=base.route.route_id,
        seed=seed,
        summary=summary,
        events=events,
        steps=steps,
        duration_game=base.world.time,
        duration_system=time.perf_counter() - t0,
        error=error,
    )
