"""Titles and labels on maps (``draw_label``): a fill surrounded by its outline, never cut off."""

import cv2
import numpy as np
import pytest

from pcsg_bench.envs.render import LabelStyle, draw_label

BG = (96, 122, 88)  # BGR map ground
WHITE = (255, 255, 255)
TITLE = "town05-long-like/03  1873 m, 14 junctions"


def _draw(text: str, size: tuple[int, int], org: tuple[int, int], style=None) -> np.ndarray:
    img = np.empty((*size, 3), np.uint8)
    img[:] = BG
    draw_label(img, text, org, style)
    return img


def _masks(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pixels the label changed, pixels exactly the text colour)."""
    changed = (img != BG).any(axis=2)
    fill = (img == WHITE).all(axis=2)
    return changed, fill


def test_the_fill_is_the_text_colour_and_the_outline_surrounds_it():
    img = _draw("Slow 12 m", (40, 160), (8, 26))  # no descenders
    changed, fill = _masks(img)
    assert fill.sum() > 60  # the glyphs' cores are exactly the text colour
    # No fill pixel touches the background: the outline is all around the glyphs.
    grown = cv2.dilate(fill.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert changed[grown].all()
    # The rim (changed pixels next to the background) is the dark outline, not the fill.
    rim = changed & cv2.dilate((~changed).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert img[rim].mean() < np.mean(BG)
    assert not (fill & rim).any()
    # Fill and outline are concentric (a wider thick-stroke outline shifted them apart).
    ys, xs = np.nonzero(changed)
    fy, fx = np.nonzero(fill)
    assert abs((xs.min() + xs.max()) - (fx.min() + fx.max())) <= 2
    assert abs((ys.min() + ys.max()) - (fy.min() + fy.max())) <= 2
    # One outline px each side, plus the antialiased edges of the fill and of the outline.
    assert abs((xs.max() - xs.min()) - (fx.max() - fx.min())) <= 6
    # The baseline is where it was asked: the text stands on row 26, from column 8.
    assert 26 - 20 < ys.min() < 26 and ys.max() <= 26 + 2 and 6 <= xs.min() <= 9


def test_a_long_title_on_a_narrow_image_is_shrunk_to_fit():
    wide = _draw(TITLE, (40, 600), (8, 22))
    narrow = _draw(TITLE, (40, 220), (8, 22))
    margin = LabelStyle().margin
    for img in (wide, narrow):
        changed, fill = _masks(img)
        cols = np.flatnonzero(changed.any(axis=0))
        assert cols[-1] < img.shape[1] - margin + 1  # nothing reaches (or passes) the edge
        assert fill.any()
    w_cols = np.flatnonzero(_masks(wide)[0].any(axis=0))
    n_cols = np.flatnonzero(_masks(narrow)[0].any(axis=0))
    assert w_cols[-1] - w_cols[0] > 300  # the wide image keeps the full size
    # The narrow one is the whole title, smaller: it spans the width available (the image less
    # a margin at each end), not less; it may start left of x=8 but inside the image.
    available = 220 - 2 * margin
    assert 0.85 * available < n_cols[-1] - n_cols[0] + 1 <= available + 1
    assert n_cols[0] >= margin - 1


def test_a_label_near_the_right_edge_moves_left_to_stay_whole():
    img = _draw("crossing", (40, 120), (110, 22), LabelStyle())
    changed, fill = _masks(img)
    cols = np.flatnonzero(changed.any(axis=0))
    assert fill.any() and cols[-1] < 120 - LabelStyle().margin + 1
    # The same text drawn with room to spare has the same width: nothing was cut.
    free = np.flatnonzero(_masks(_draw("crossing", (40, 300), (8, 22)))[0].any(axis=0))
    assert cols[-1] - cols[0] == free[-1] - free[0]


@pytest.mark.parametrize("outline", [1, 2])
def test_styles_set_the_colours_and_the_outline_width(outline):
    style = LabelStyle(color=(0, 0, 255), outline_color=(255, 0, 0), outline=outline)
    img = _draw("Red", (40, 100), (10, 28), style)
    changed = (img != BG).any(axis=2)
    fill = (img == (0, 0, 255)).all(axis=2)
    assert fill.sum() > 20
    fx = np.flatnonzero(fill.any(axis=0))
    xs = np.flatnonzero(changed.any(axis=0))
    # The outline reaches `outline` px (and an antialiased one) past the fill on each side.
    assert outline <= fx.min() - xs.min() <= outline + 2
    assert outline <= xs.max() - fx.max() <= outline + 2
