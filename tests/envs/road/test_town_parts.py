"""The town builder's parts: the public names of ``town``, typed props and road pieces."""

import math

import numpy as np
import pytest

from pcsg_bench.envs.road import town, town_model, town_spec
from pcsg_bench.envs.road.town_builder.road_pieces import (
    ArcPiece,
    LinePiece,
    centerline_pieces,
    sample_centerline,
)
from pcsg_bench.envs.road.town_model import Buildings, ParkedCars, Poles
from tests.conftest import tiny_town


@pytest.mark.parametrize("name", town.__all__)
def test_every_public_name_of_town_is_its_model_or_spec_name(name):
    if name == "build_town":
        assert town.build_town.__module__ == town.__name__
        return
    home = town_model if hasattr(town_model, name) else town_spec
    assert getattr(home, name) is getattr(town, name)


def test_prop_tables_name_the_columns_of_their_rows():
    t = tiny_town("signal")
    b = t.buildings
    assert isinstance(b, Buildings) and b.shape == (len(b), 6) and len(b) > 0
    for k, col in enumerate(Buildings.COLUMNS):
        column = getattr(b, col)
        assert np.shares_memory(column, b.rows)  # a view, no copy
        np.testing.assert_array_equal(column, b.rows[:, k])
    np.testing.assert_array_equal(b.footprints, b.rows[:, :5])
    np.testing.assert_array_equal(np.asarray(b), b.rows)
    for row, cx, h in zip(b, b.cx, b.height, strict=True):  # rows as in release 0.1
        assert row.shape == (6,) and row[0] == cx and row[5] == h
    assert isinstance(t.poles, Poles) and t.poles.rows.shape[1] == len(Poles.COLUMNS) == 4
    assert isinstance(t.parked_cars, ParkedCars) and t.parked_cars.shape[1] == 5


def test_prop_tables_of_no_rows_are_empty():
    for table in (Buildings, Poles, ParkedCars):
        empty = table.from_rows([])
        assert len(empty) == 0 and empty.shape == (0, len(table.COLUMNS))
        assert list(empty) == []


def test_a_ring_corner_is_a_quarter_circle_tangent_to_both_straights():
    pieces = centerline_pieces(
        (0.0, -50.0), [((0.0, -100.0), (0.0, 0.0), (100.0, 0.0))], (50.0, 0.0), 20.0
    )
    line_in, arc, line_out = pieces
    assert isinstance(line_in, LinePiece) and isinstance(arc, ArcPiece)
    assert line_in.end == (0.0, -20.0) and line_out.start == (20.0, 0.0)
    assert arc.center == (20.0, -20.0) and arc.radius == 20.0
    assert arc.sweep == pytest.approx(-math.pi / 2)  # a right turn: clockwise
    pts = arc.points()
    np.testing.assert_allclose(pts[0], line_in.end, atol=1e-12)
    np.testing.assert_allclose(pts[-1], line_out.start, atol=1e-12)
    # The curb-side lane of a right curve runs inside it.
    assert arc.lane(1.75, 3.5, 10.0).length < line_in.lane(1.75, 3.5, 10.0).length


def test_a_reversed_piece_runs_back_over_the_same_points():
    for piece in (LinePiece((0.0, 0.0), (10.0, 5.0)), ArcPiece((1.0, 2.0), 20.0, 0.25, 1.5)):
        assert piece.reversed().reversed() == piece
        np.testing.assert_allclose(piece.reversed().points(), piece.points()[::-1], atol=1e-9)


def test_a_sampled_centre_line_keeps_shared_ends_once():
    pieces = [LinePiece((0.0, 0.0), (10.0, 0.0)), LinePiece((10.0, 0.0), (10.0, 10.0))]
    line = sample_centerline(pieces)
    assert len(line) == len(pieces[0].points()) + len(pieces[1].points()) - 1
    assert not (np.diff(line, axis=0) == 0).all(axis=1).any()
