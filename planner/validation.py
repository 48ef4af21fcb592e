"""Input checks shared by the planner's types: each failure is a PlannerInputError naming the
field."""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Integral, Real

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerInputError

Vector3 = tuple[float, float, float]


def finite_float(field: str, value: object) -> float:
    """`value` as a finite float, else PlannerInputError naming `field`."""
    if type(value) is float and math.isfinite(value):  # fast path: already clean
        return value
    if isinstance(value, bool) or not isinstance(value, Real):
        raise PlannerInputError(field, f"must be a real number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise PlannerInputError(field, f"must be finite, got {number!r}")
    return number


def positive_float(field: str, value: object) -> float:
    """`value` as a finite float > 0, else PlannerInputError naming `field`."""
    number = finite_float(field, value)
    if number <= 0.0:
        raise PlannerInputError(field, f"must be > 0, got {number!r}")
    return number


def nonnegative_float(field: str, value: object) -> float:
    """`value` as a finite float >= 0, else PlannerInputError naming `field`."""
    number = finite_float(field, value)
    if number < 0.0:
        raise PlannerInputError(field, f"must be >= 0, got {number!r}")
    return number


def integer(field: str, value: object, minimum: int) -> int:
    """`value` as an int >= `minimum` (no bools, no floats), else PlannerInputError."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise PlannerInputError(field, f"must be an integer, got {value!r}")
    number = int(value)
    if number < minimum:
        raise PlannerInputError(field, f"must be >= {minimum}, got {number}")
    return number


def vector3(field: str, value: object) -> Vector3:
    """`value` (any length-3 sequence or array) as a tuple of three finite floats."""
    if is_clean3(value):  # fast path: already clean
        return value  # type: ignore[return-value]
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64:
        x, y, z = value.tolist()
        if math.isfinite(x + y + z):  # fast path: a clean float array
            return (x, y, z)
    try:
        items = list(value) if isinstance(value, Iterable) else None
    except TypeError:
        items = None
    if items is None or len(items) != 3:
        raise PlannerInputError(field, f"must be 3 numbers (north, east, down), got {value!r}")
    x, y, z = (finite_float(f"{field}[{i}]", _scalar(item)) for i, item in enumerate(items))
    return (x, y, z)


def is_clean3(value: object) -> bool:
    """Whether `value` is a tuple of three finite Python floats (what vector3 gives): the
    hot paths take such values as they are."""
    return (
        type(value) is tuple
        and len(value) == 3
        and type(value[0]) is float
        and type(value[1]) is float
        and type(value[2]) is float
        and math.isfinite(value[0] + value[1] + value[2])
    )


def point3(field: str, value: object) -> NDArray[np.float64]:
    """`value` as a finite float array of shape (3,) (fast for arrays and tuples)."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != (3,) or not np.isfinite(array).all():
        return np.array(vector3(field, value))  # raises the precise error
    return array


def choice(field: str, value: object, allowed: tuple[str, ...]) -> str:
    """`value` if it is one of `allowed`, else PlannerInputError naming `field`."""
    if not isinstance(value, str) or value not in allowed:
        raise PlannerInputError(field, f"must be one of {', '.join(allowed)}; got {value!r}")
    return value


def _scalar(item: object) -> object:
    """A numpy scalar as a Python number; anything else unchanged."""
    to_python = getattr(item, "item", None)
    if callable(to_python) and getattr(item, "ndim", 1) == 0:
        return to_python()
    return item
