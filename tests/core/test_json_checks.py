"""Tests of the JSON value checks (pcsg_bench.core.json_checks): one ValueError naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcsg_bench.core.json_checks import (
    check_finite,
    check_int,
    check_mapping,
    check_str,
    check_xy,
)


def test_check_finite_accepts_reals_and_numpy_scalars():
    assert check_finite("x", 2) == 2.0 and type(check_finite("x", 2)) is float
    assert check_finite("x", -1.5) == -1.5
    for value in (np.float32(0.25), np.float64(3.0), np.int64(4), np.uint8(7)):
        out = check_finite("x", value)
        assert out == float(value) and type(out) is float
    assert check_finite("x", 0.0, minimum=0.0) == 0.0


@pytest.mark.parametrize("value", [True, False, np.bool_(True), "1.0", None, [1.0], 1j])
def test_check_finite_refuses_non_numbers_and_bools(value):
    with pytest.raises(ValueError, match=r"^meta\.route_length must be a number, got "):
        check_finite("meta.route_length", value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float32("nan")])
def test_check_finite_refuses_nan_and_infinity(value):
    with pytest.raises(ValueError, match=r"^event time must be finite, got "):
        check_finite("event time", value)


def test_check_finite_names_its_minimum():
    with pytest.raises(
        ValueError, match=r"^outside_route_lanes_m must be finite and >= 0\.0, got -1\.0$"
    ):
        check_finite("outside_route_lanes_m", -1, minimum=0.0)


def test_check_int_accepts_integers_and_numpy_integers():
    for value in (0, -3, np.int32(5), np.int64(2**40), np.uint16(9)):
        out = check_int("seed", value)
        assert out == int(value) and type(out) is int


@pytest.mark.parametrize("value", [True, False, np.bool_(False), 1.0, np.float64(2.0), "3", None])
def test_check_int_refuses_bools_floats_and_strings(value):
    with pytest.raises(ValueError, match=r"^index must be an int, got "):
        check_int("index", value)


def test_check_xy_accepts_any_pair_of_reals():
    assert check_xy("position", [1, 2]) == (1.0, 2.0)
    assert check_xy("position", (0.5, -0.5)) == (0.5, -0.5)
    out = check_xy("position", np.array([1.25, -3.5], np.float32))
    assert out == (1.25, -3.5) and all(type(v) is float for v in out)


@pytest.mark.parametrize("value", ["ab", b"xy", {"x": 1, "y": 2}, 3.0, [1.0], [1, 2, 3], None])
def test_check_xy_refuses_what_is_not_a_pair(value):
    with pytest.raises(ValueError, match=r"^event position must be \[x, y\], got "):
        check_xy("event position", value)


def test_check_xy_names_the_bad_coordinate():
    with pytest.raises(ValueError, match=r"^event position y must be a number, got True$"):
        check_xy("event position", [1.0, True])
    with pytest.raises(ValueError, match=r"^event position x must be finite, got nan$"):
        check_xy("event position", [math.nan, 1.0])


def test_check_str_and_check_mapping():
    assert check_str("route_id", "r0") == "r0"
    with pytest.raises(ValueError, match=r"^route_id must be a string, got 3$"):
        check_str("route_id", 3)
    doc = {"a": 1}
    assert check_mapping("scores", doc) is doc
    with pytest.raises(ValueError, match=r"^scores must be a JSON object, got list$"):
        check_mapping("scores", [1, 2])
