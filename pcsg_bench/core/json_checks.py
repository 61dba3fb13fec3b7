"""Checks for values read from JSON documents and passed to record types: one clear ValueError
naming the field, never a silent coercion."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

__all__ = ["check_finite", "check_int", "check_mapping", "check_str", "check_xy"]


def check_finite(name: str, value: Any, *, minimum: float | None = None) -> float:
    """``value`` as a finite float (>= ``minimum`` if given); ValueError naming ``name``."""
    # numbers.Real also admits numpy scalars (np.float32 positions from the simulator).
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or (minimum is not None and value < minimum):
        bound = "" if minimum is None else f" and >= {minimum}"
        raise ValueError(f"{name} must be finite{bound}, got {value!r}")
    return value


def check_int(name: str, value: Any) -> int:
    """``value`` as an int (bools refused); ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an int, got {value!r}")
    return int(value)


def check_xy(name: str, value: Any) -> tuple[float, float]:
    """``value`` as a finite ``(x, y)`` pair; ValueError naming ``name``."""
    # Any length-2 sequence or array of reals: lists, tuples, numpy arrays.
    if isinstance(value, str | bytes | Mapping):
        raise ValueError(f"{name} must be [x, y], got {value!r}")
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name} must be [x, y], got {value!r}") from None
    if len(items) != 2:
        raise ValueError(f"{name} must be [x, y], got {value!r}")
    return check_finite(f"{name} x", items[0]), check_finite(f"{name} y", items[1])


def check_str(name: str, value: Any) -> str:
    """``value`` if it is a string; ValueError naming ``name``."""
    if not isinstance(value, str):
        raise ValueError(f"{name} must be a string, got {value!r}")
    return value


def check_mapping(name: str, value: Any) -> Mapping[str, Any]:
    """``value`` if it is a mapping (a JSON object); ValueError naming ``name``."""
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} must be a JSON object, got {type(value).__name__}")
    return value
