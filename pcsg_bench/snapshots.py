"""Videos and still frames of a route with its sensors (the library behind ``pcsg-bench render``).

* :func:`render_route_video` drives a route and writes the env's debug view (top-down map with
  route and actors | front camera | LiDAR BEV) as a browser-playable H.264 mp4
  (:class:`~pcsg_bench.envs.video.VideoWriter`).
* :func:`render_route_frame` drives a route to frame ``K`` and writes PNGs of what the sensors and
  labels show at that instant: the camera, the LiDAR BEV, both segmentations, the debug view, and
  the scalar labels as JSON. :func:`capture_frame` returns those pictures (a :class:`Snapshot`)
  instead, e.g. for the README's pictures (``scripts/make_readme_pictures.py``).

Both drive with a registered agent (default ``route_follower``: follows the route and ignores
traffic rules, so it also runs red lights) through :func:`pcsg_bench.rollout.run_episode`, so the
frames are those an evaluation with the same seed sees. Frame ``K`` is the observation after
``K`` env steps (frame 0: right after the reset).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

import pcsg_bench  # noqa: F401  (registers PCSGUrban-v0)
from pcsg_bench.agents.registry import make_agent
from pcsg_bench.core.atomic import atomic_write
from pcsg_bench.envs.render import render_debug_topdown, write_png
from pcsg_bench.envs.sensors.suite import colorize_bev, colorize_segmentation
from pcsg_bench.envs.video import VideoWriter
from pcsg_bench.rollout import run_episode

if TYPE_CHECKING:
    from pcsg_bench.envs.road.routes import Route

__all__ = ["Snapshot", "capture_frame", "render_route_frame", "render_route_video"]


def _make_env(suite: str, route: int | str, sensors: str, max_steps: int | None):
    kwargs = {"max_episode_steps": int(max_steps)} if max_steps is not None else {}
    return gym.make(
        "PCSGUrban-v0",
        suite=suite,
        route=route,
        sensors=sensors,
        render_mode="rgb_array",
        disable_env_checker=True,
        **kwargs,
    )


def _sensors_for(agent: object, sensors: str | None) -> str:
    """The preset asked for, else the one the agent declares (a checkpoint's), else paper."""
    return sensors if sensors is not None else getattr(agent, "sensors", None) or "paper"


def render_route_video(
    suite: str,
    route: int | str,
    out_mp4: str | os.PathLike[str],
    seed: int = 0,
    sensors: str | None = None,
    agent_name: str = "route_follower",
    max_steps: int | None = None,
    fps: float = 10.0,
) -> Path:
    """Drive one route and write the debug view of every step to an mp4.

    Args:
        suite: Route suite name (``smoke``, ``training``, ``town05-long-like``, ...).
        route: Route id or index in the suite.
        out_mp4: Output path (must end in ``.mp4``; parent folders are created).
        seed: Reset seed (world and traffic).
        sensors: Sensor preset (``paper`` or ``small``); None: the agent's own (a learned
            agent's checkpoint preset), else ``paper``.
        agent_name: Registered agent name or ``module:Class`` driving the route.
        max_steps: Stop after this many env steps (default: until the route ends).
        fps: Video frame rate [1/s] (the env runs at 10 Hz).

    Returns:
        The path of the written video (frames = steps + 1, the reset frame included).

    Raises:
        ValueError: Bad suite, route, preset, agent, path or ``max_steps``; or the agent failed.
    """
    if max_steps is not None and int(max_steps) < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    agent = make_agent(agent_name)
    sensors = _sensors_for(agent, sensors)
    # On any failure the writer removes its partial file: no half video is left at out_mp4.
    with VideoWriter(out_mp4, fps=fps) as writer:
        env = _make_env(suite, route, sensors, max_steps)
        try:
            result = run_episode(
                env,
                agent,
                seed=seed,
                route=route,
                on_step=lambda e, _o, _i: writer.add(e.render()),
            )
        finally:
            env.close()
        if result.error is not None:
            raise ValueError(f"the agent failed on route {route!r}: {result.error}")
    return writer.path


def render_route_frame(
    suite: str,
    route: int | str,
    frame_k: int,
    out_dir: str | os.PathLike[str],
    seed: int = 0,
    sensors: str | None = None,
    agent_name: str = "route_follower",
) -> dict[str, Path]:
    """Drive a route to frame ``frame_k`` and write what the sensors and labels show there.

    Files written in ``out_dir`` (created if needed): ``camera.png`` (the ``rgb`` observation),
    ``lidar_bev.png`` (``lidar_bev``: points at or below the height split blue, above yellow),
    ``seg_front.png`` and ``seg_topdown.png`` (4 classes: road purple, non-drivable magenta,
    objects dark blue, other yellow), ``debug.png`` (the env's debug view) and ``labels.json``
    (``traffic_light``, ``stop_sign``, ``stop_line``, route, seed, frame).

    Args:
        suite: Route suite name.
        route: Route id or index in the suite.
        frame_k: Frame to capture (observation after ``frame_k`` env steps; 0 = after reset).
        out_dir: Output folder.
        seed: Reset seed.
        sensors: Sensor preset (``paper`` or ``small``); None: the agent's own (a learned
            agent's checkpoint preset), else ``paper``.
        agent_name: Registered agent name or ``module:Class`` driving the route.

    Returns:
        File name stem (``camera``, ``lidar_bev``, ``seg_front``, ``seg_topdown``, ``debug``,
        ``labels``) → path.

    Raises:
        ValueError: Bad arguments, the agent failed, or the route ended before ``frame_k``.
    """
    snap = capture_frame(suite, route, frame_k, seed, sensors, agent_name)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images = {
        "camera": snap.camera,
        "lidar_bev": snap.lidar_bev,
        "seg_front": colorize_segmentation(snap.labels["seg_front"]),
        "seg_topdown": colorize_segmentation(snap.labels["seg_topdown"]),
        "debug": snap.debug,
    }
    paths = {name: write_png(out / f"{name}.png", rgb[..., ::-1]) for name, rgb in images.items()}
    labels = snap.labels
    line = labels["stop_line"]
    info = {
        "suite": suite,
        "route": snap.route.route_id,
        "seed": int(seed),
        "frame": snap.frame,
        "sensors": snap.sensors,
        "agent": agent_name,
        "traffic_light": int(labels["traffic_light"]),
        "stop_sign": int(labels["stop_sign"]),
        "stop_line": None if np.isnan(line).any() else np.round(line.astype(float), 3).tolist(),
    }
    path = out / "labels.json"
    text = json.dumps(info, indent=2) + "\n"
    atomic_write(path, lambda f: f.write(text), "w")
    paths["labels"] = path
    return paths


@dataclass(frozen=True)
class Snapshot:
    """What the sensors, labels and debug views show at one frame of a route (RGB uint8 images).

    Attributes:
        frame: The frame (env steps after the reset).
        sensors: The sensor preset it was driven with.
        route: The route driven.
        obs: The observation at that frame.
        labels: The env's labels there (:meth:`PCSGUrbanEnv.labels`).
        camera: The front camera (the ``rgb`` observation).
        lidar_bev: The LiDAR BEV pseudo-image, both channels coloured (:func:`colorize_bev`).
        topdown: The top-down panel of the debug view (heading-up, ego-centred).
        debug: The env's whole debug view (``render()``: top-down | camera | LiDAR BEV).
    """

    frame: int
    sensors: str
    route: Route
    obs: dict
    labels: dict
    camera: np.ndarray
    lidar_bev: np.ndarray
    topdown: np.ndarray
    debug: np.ndarray


def capture_frame(
    suite: str,
    route: int | str,
    frame_k: int,
    seed: int = 0,
    sensors: str | None = None,
    agent_name: str = "route_follower",
) -> Snapshot:
    """Drive a route to frame ``frame_k`` (an evaluation's frame) and capture what it shows.

    Args:
        suite: Route suite name.
        route: Route id or index in the suite.
        frame_k: Frame to capture (observation after ``frame_k`` env steps; 0 = after reset).
        seed: Reset seed.
        sensors: Sensor preset (``paper`` or ``small``); None: the agent's own (a learned
            agent's checkpoint preset), else ``paper``.
        agent_name: Registered agent name or ``module:Class`` driving the route.

    Raises:
        ValueError: Bad arguments, the agent failed, or the route ended before ``frame_k``.
    """
    if int(frame_k) < 0:
        raise ValueError(f"frame_k must be >= 0, got {frame_k}")
    frame_k = int(frame_k)
    agent = make_agent(agent_name)
    sensors = _sensors_for(agent, sensors)
    captured: list[Snapshot] = []
    calls = [0]

    def on_step(env, obs, _info) -> None:
        if calls[0] == frame_k:
            base = env.unwrapped
            top = render_debug_topdown(base.world, base.route)
            captured.append(
                Snapshot(
                    frame=frame_k,
                    sensors=sensors,
                    route=base.route,
                    obs=obs,
                    labels=base.labels(),
                    camera=obs["rgb"],
                    lidar_bev=colorize_bev(obs["lidar_bev"]),
                    topdown=np.ascontiguousarray(top[..., ::-1]),
                    debug=env.render(),
                )
            )
        calls[0] += 1

    env = _make_env(suite, route, sensors, max_steps=max(frame_k, 1))
    try:
        result = run_episode(env, agent, seed=seed, route=route, on_step=on_step)
    finally:
        env.close()
    if result.error is not None:
        raise ValueError(f"the agent failed on route {route!r}: {result.error}")
    if not captured:
        raise ValueError(
            f"route {route!r} ended after {result.steps} steps, before frame {frame_k}"
        )
    return captured[0]
