"""Render the README's picture strip from the simulation: camera, LiDAR BEV, top-down, route map.

The pictures are those an evaluation sees (the library's own renderers, through
:func:`pcsg_bench.snapshots.capture_frame` and the route map of ``pcsg-bench routes show``): the
expert drives a fixed route with a fixed seed to a fixed frame, so the output is the same on every
run. Written as PNGs (best zlib compression) into ``--out``:

* ``camera.png``: the front camera (the ``rgb`` observation);
* ``lidar_bev.png``: the LiDAR BEV pseudo-image (ground points blue, points above yellow);
* ``topdown.png``: the top-down panel of the env's debug view (heading-up, route in blue);
* ``route_map.png``: the whole route on its town's map, with its scenarios.

Usage: ``python scripts/make_readme_pictures.py`` (writes ``docs/images/``; about 15 s).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pcsg_bench.envs.render import draw_route_map, write_png
from pcsg_bench.snapshots import capture_frame

OUT = Path(__file__).resolve().parent.parent / "docs" / "images"
SUITE = "town05-long-like"
ROUTE = "town05-long-like/00"
SEED = 0
# LB1.0's scenarios in view: a DynamicObjectCrossing walker steps out beside its vending machine,
# ControlLoss debris lies on the lane ahead, a bus waits at the junction.
FRAME = 137
SENSORS = "paper"
AGENT = "expert"
SENSOR_PICTURES = ("camera", "lidar_bev", "topdown")
"""The :class:`~pcsg_bench.snapshots.Snapshot` images written, by file name stem."""


def make_pictures(
    out: Path,
    suite: str = SUITE,
    route: str = ROUTE,
    frame: int = FRAME,
    seed: int = SEED,
    sensors: str = SENSORS,
) -> dict[str, Path]:
    """Drive ``route`` to ``frame`` and write the pictures into ``out``; name stem → path."""
    snap = capture_frame(suite, route, frame, seed=seed, sensors=sensors, agent_name=AGENT)
    paths = {
        name: write_png(out / f"{name}.png", getattr(snap, name)[..., ::-1])
        for name in SENSOR_PICTURES
    }
    paths["route_map"] = out / "route_map.png"
    draw_route_map(snap.route, paths["route_map"])
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command line: ``--out``, and the route, frame, seed and sensor preset to picture."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"folder (default {OUT})")
    parser.add_argument("--suite", default=SUITE, help=f"route suite (default {SUITE})")
    parser.add_argument("--route", default=ROUTE, help=f"route id (default {ROUTE})")
    parser.add_argument("--frame", type=int, default=FRAME, help=f"env steps (default {FRAME})")
    parser.add_argument("--seed", type=int, default=SEED, help=f"reset seed (default {SEED})")
    parser.add_argument("--sensors", default=SENSORS, help=f"sensor preset (default {SENSORS})")
    args = parser.parse_args(argv)
    try:
        paths = make_pictures(args.out, args.suite, args.route, args.frame, args.seed, args.sensors)
    except (OSError, ValueError) as exc:
        print(f"make_readme_pictures: error: {exc}", file=sys.stderr)
        return 2
    total = 0
    for path in paths.values():
        size = path.stat().st_size
        total += size
        print(f"{path}  {size / 1024:.0f} KiB")
    print(f"total {total / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
