"""``scripts/make_readme_pictures.py``: the README's pictures, from the simulation, reproducible."""

from pathlib import Path

import cv2
import numpy as np

from tests.scripts.script_module import ROOT, load_script

IMAGES = ROOT / "docs" / "images"
NAMES = ("camera", "lidar_bev", "topdown", "route_map")


def _script():
    return load_script("make_readme_pictures")


def _check_picture(path: Path) -> np.ndarray:
    img = cv2.imread(str(path))
    assert img is not None, path
    # Not blank: several colours, and real contrast.
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 8, path
    assert img.std() > 10, path
    return img


def _check_bev(path: Path) -> None:
    """Both LiDAR channels are coloured: ground points blue, points above yellow (BGR here)."""
    b, _g, r = (c.astype(int) for c in cv2.split(cv2.imread(str(path))))
    assert ((b > 100) & (r < 50)).sum() > 100  # blue: ground
    assert ((r > 100) & (b < 50)).sum() > 10  # yellow: above the height split


def test_main_writes_the_four_pictures_the_same_on_every_run(tmp_path, capsys):
    script = _script()
    argv = ["--suite", "smoke", "--route", "smoke/signal-left", "--frame", "8", "--sensors"]
    assert script.main([*argv, "small", "--out", str(tmp_path / "a")]) == 0
    assert "total" in capsys.readouterr().out
    shapes = {"camera": (96, 128, 3), "lidar_bev": (128, 128, 3), "topdown": (480, 480, 3)}
    for name in NAMES:
        img = _check_picture(tmp_path / "a" / f"{name}.png")
        assert img.shape == shapes.get(name, img.shape), name
    assert _check_picture(tmp_path / "a" / "route_map.png").shape[0] > 200
    _check_bev(tmp_path / "a" / "lidar_bev.png")
    # Deterministic: a second run writes the same bytes.
    script.make_pictures(
        tmp_path / "b", "smoke", "smoke/signal-left", frame=8, seed=0, sensors="small"
    )
    for name in NAMES:
        a, b = (tmp_path / d / f"{name}.png" for d in ("a", "b"))
        assert a.read_bytes() == b.read_bytes(), name


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    assert _script().main(["--suite", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err


def test_the_committed_pictures_are_there_and_small():
    sizes = {}
    for name in NAMES:
        path = IMAGES / f"{name}.png"
        _check_picture(path)
        sizes[name] = path.stat().st_size
    assert sum(sizes.values()) < 1_000_000, sizes
    _check_bev(IMAGES / "lidar_bev.png")
    assert cv2.imread(str(IMAGES / "camera.png")).shape == (300, 400, 3)  # the paper preset
