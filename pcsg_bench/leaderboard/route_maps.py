"""Per-route infraction maps: where on the route each infraction happened.

``leaderboard --maps`` draws one map per route record (:func:`plot_route_map`) at
:func:`route_map_path`, a file name made safe from the run's label and the route id. Plots use
matplotlib's object API on the Agg canvas (headless; pyplot and its global backend are never
touched); :func:`agg_figure` is shared with the report's bar plots.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pcsg_bench.core.events import Event
from pcsg_bench.core.file_names import safe_file_name, safe_id_file_name
from pcsg_bench.leaderboard.records import RouteRecord

__all__ = ["INFRACTION_STYLE", "agg_figure", "plot_route_map", "route_map_path"]

INFRACTION_STYLE: Mapping[str, tuple[str, str, str]] = {
    "collisions_pedestrian": ("#d62728", "o", "Collision pedestrian"),
    "collisions_vehicle": ("#1f77b4", "s", "Collision vehicle"),
    "collisions_layout": ("#ff7f0e", "^", "Collision static"),
    "red_light": ("#e377c2", "P", "Red light"),
    "stop_infraction": ("#8c564b", "X", "Stop sign"),
    "outside_route_lanes": ("#17becf", "v", "Off-road"),
    "route_dev": ("#9467bd", "D", "Route deviation"),
    "route_timeout": ("#7f7f7f", "*", "Timeout"),
    "vehicle_blocked": ("#000000", "h", "Blocked"),
    "min_speed_infractions": ("#bcbd22", "<", "Min speed (LB2.0)"),
    "scenario_timeouts": ("#2ca02c", ">", "Scenario timeout (LB2.0)"),
}
"""Per event type (:data:`~pcsg_bench.core.events.EVENT_TYPES`): (colour, matplotlib marker,
legend label) used on the route maps."""

#: The events that end a route: drawn first, larger, so that an infraction at the same place
#: (a collision where the car then got blocked) stays visible on top of them.
ROUTE_ENDINGS = ("route_timeout", "vehicle_blocked")
#: Margin around the route (and its events) of a zoomed map, as a fraction of its larger side.
MAP_MARGIN = 0.15
#: The smallest margin [m without a background; px with one].
MIN_MAP_MARGIN = 20.0


def agg_figure(width: float, height: float) -> Any:
    """A matplotlib Figure drawn by the Agg canvas (no pyplot, no global backend)."""
    # The Figure object API renders through Agg on savefig without pyplot's global state.
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def _event_type_xy(event: Event | Mapping[str, Any]) -> tuple[str, float, float]:
    if isinstance(event, Event):
        return event.type, event.position[0], event.position[1]
    if not isinstance(event, Mapping) or "type" not in event or "position" not in event:
        raise ValueError(f"an event needs 'type' and 'position', got {event!r}")
    kind = event["type"]
    if kind not in INFRACTION_STYLE:
        raise ValueError(f"unknown event type {kind!r}")
    x, y = event["position"]
    return kind, float(x), float(y)


def route_map_path(
    out_dir: str | os.PathLike[str], record: RouteRecord, label: str | None = None
) -> Path:
    """Where ``leaderboard --maps`` draws a record's map: ``OUT/maps/<label>_<route>_seed<n>.png``.

    The label (default: the record's agent) and the route id come from a results file or a
    user, so they are made safe file names (:func:`~pcsg_bench.core.file_names.safe_file_name`,
    :func:`~pcsg_bench.core.file_names.safe_id_file_name`, which keeps ordinary route ids
    readable): the map always lands inside ``OUT/maps``, and two labels never share a map.
    """
    name = safe_file_name(record.agent if label is None else label)
    route = safe_id_file_name(record.route_id)
    return Path(out_dir) / "maps" / f"{name}_{route}_seed{record.seed}.png"


def plot_route_map(
    out_png: str | os.PathLike[str],
    background_bgr: np.ndarray | None,
    world_to_pixel: Callable[[np.ndarray], np.ndarray] | None,
    route_xy: np.ndarray,
    events: Sequence[Event | Mapping[str, Any]],
    title: str,
) -> Path:
    """Draw a route and mark every event where it happened, one marker/colour per type.

    Args:
        out_png: output image path.
        background_bgr: town map image (H, W, 3) uint8 in OpenCV's BGR order, or None to plot
            in metric world coordinates (x east, y north, equal aspect).
        world_to_pixel: maps an (N, 2) array of world [x, y] metres to (N, 2) pixel [column,
            row] of ``background_bgr``; required with a background, ignored without one.
        route_xy: (N, 2) dense route polyline in world metres.
        events: :class:`Event` objects or dicts with ``type`` and ``position`` [x, y].
        title: figure title.

    Returns:
        The path written.

    Raises:
        ValueError: on a malformed route, background, transform or event.
    """
    route = np.asarray(route_xy, dtype=np.float64)
    if route.ndim != 2 or route.shape[1] != 2 or len(route) < 2:
        raise ValueError(f"route_xy must be an (N >= 2, 2) array, got shape {route.shape}")
    parsed = [_event_type_xy(e) for e in events]
    pts = np.array([[x, y] for _, x, y in parsed], dtype=np.float64).reshape(-1, 2)
    img, to_plot = _map_view(background_bgr, world_to_pixel)
    route_p, pts_p = to_plot(route), to_plot(pts)
    ax = _route_map_axes(img)
    ax.plot(route_p[:, 0], route_p[:, 1], "-", color="#2ca02c", lw=2, label="Route", zorder=2)
    order = [*ROUTE_ENDINGS, *(k for k in INFRACTION_STYLE if k not in ROUTE_ENDINGS)]
    for z, kind in enumerate(order):
        sel = [i for i, (k, _, _) in enumerate(parsed) if k == kind]
        if not sel:
            continue
        colour, marker, label = INFRACTION_STYLE[kind]
        ax.scatter(
            pts_p[sel, 0],
            pts_p[sel, 1],
            c=colour,
            marker=marker,
            s=170 if kind in ROUTE_ENDINGS else 90,
            edgecolors="white",
            linewidths=0.8,
            label=f"{label} ({len(sel)})",
            zorder=4 + 0.01 * z,
        )
    # Start and goal on top, hollow: an event under them stays visible.
    for xy, marker, label in ((route_p[0], "o", "Start"), (route_p[-1], "s", "Goal")):
        ax.plot(*xy, marker, mfc="none", mec="#2ca02c", mew=2.5, ms=13, label=label, zorder=5)
    _zoom(ax, np.concatenate([route_p, pts_p]), flip_y=img is not None)
    ax.set_title(title)
    # Beside the map, never over the route.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.85)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(out)
    return out


def _zoom(ax: Any, xy: np.ndarray, flip_y: bool) -> None:
    """Limit ``ax`` to the bounding box of ``xy`` (the route and its events) plus a margin."""
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    margin = max(MAP_MARGIN * float((hi - lo).max()), MIN_MAP_MARGIN)
    width, height = hi - lo + 2 * margin
    # The figure takes the view's aspect (the map 7 in on its longer side, the legend beside it).
    scale = 7.0 / max(width, height)
    ax.figure.set_size_inches(width * scale + 2.2, height * scale + 0.6)
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    if flip_y:  # image rows grow downwards
        ax.set_ylim(hi[1] + margin, lo[1] - margin)
    else:
        ax.set_ylim(lo[1] - margin, hi[1] + margin)


def _map_view(
    background_bgr: np.ndarray | None,
    world_to_pixel: Callable[[np.ndarray], np.ndarray] | None,
) -> tuple[np.ndarray | None, Callable[[np.ndarray], np.ndarray]]:
    """The checked background image (or None) and the world → plot coordinates map.

    Raises:
        ValueError: on a background that is not (H, W, 3), a missing or mis-shaped transform.
    """
    if background_bgr is None:
        return None, lambda xy: xy
    img = np.asarray(background_bgr)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"background_bgr must be (H, W, 3), got shape {img.shape}")
    if world_to_pixel is None:
        raise ValueError("world_to_pixel is required with a background image")

    def to_plot(xy: np.ndarray) -> np.ndarray:
        if len(xy) == 0:
            return xy
        px = np.asarray(world_to_pixel(xy), dtype=np.float64)
        if px.shape != xy.shape:
            raise ValueError(f"world_to_pixel returned shape {px.shape} for {xy.shape}")
        return px

    return img, to_plot


def _route_map_axes(img: np.ndarray | None) -> Any:
    """Axes of a route map: the town image in pixels, or metric world axes without one."""
    if img is not None:
        h, w = img.shape[:2]
        fig = agg_figure(8.0, 8.0 * h / max(w, 1) + 0.6)
    else:
        fig = agg_figure(8.0, 8.0)
    ax = fig.subplots()
    if img is not None:
        ax.imshow(img[..., ::-1], origin="upper")
        ax.set_xlim(0, img.shape[1])
        ax.set_ylim(img.shape[0], 0)
        ax.set_axis_off()
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x east [m]")
        ax.set_ylabel("y north [m]")
        ax.grid(True, alpha=0.3)
    return ax
