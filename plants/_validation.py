"""Input checks shared by the plants modules: clear messages naming the argument."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import NDArray

from plants.errors import InvalidParameter, InvalidSignal

FloatArray = NDArray[np.float64]


def as_vector(value: object, n: int, argument: str, *, allow_none: bool = False) -> FloatArray:
    """Return ``value`` as a finite float vector of length ``n`` or raise :class:`InvalidSignal`.

    ``None`` gives zeros when ``allow_none`` is true.
    """
    if value is None:
        if allow_none:
            return np.zeros(n)
        raise InvalidSignal(argument, f"a vector of length {n}", "None")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidSignal(argument, f"a real vector of length {n}", repr(value)) from exc
    if arr.ndim > 1 or arr.size != n:
        raise InvalidSignal(argument, f"shape ({n},)", f"shape {arr.shape}")
    arr = arr.reshape(n)
    if not np.all(np.isfinite(arr)):
        raise InvalidSignal(argument, "finite", f"{arr.tolist()}")
    return arr


def check_positive(owner: str, field: str, value: float, *, allow_zero: bool = False) -> None:
    """Raise :class:`InvalidParameter` unless ``value`` is finite and > 0 (or >= 0)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise InvalidParameter(owner, field, value, ">= 0" if allow_zero else "> 0 and finite")


def check_fields(obj: object, *, positive: tuple[str, ...], nonnegative: tuple[str, ...]) -> None:
    """Check the named dataclass fields of ``obj`` (used in ``__post_init__``)."""
    owner = type(obj).__name__
    for name in positive:
        check_positive(owner, name, getattr(obj, name))
    for name in nonnegative:
        check_positive(owner, name, getattr(obj, name), allow_zero=True)


def check_step(dt: float, argument: str = "dt") -> float:
    """Return ``dt`` as a float if it is finite and > 0, else raise :class:`InvalidSignal`."""
    try:
        value = float(dt)
    except (TypeError, ValueError) as exc:
        raise InvalidSignal(argument, "a positive number of seconds", repr(dt)) from exc
    if not math.isfinite(value) or value <= 0:
        raise InvalidSignal(argument, "a positive finite number of seconds", repr(dt))
    return value
