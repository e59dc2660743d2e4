"""Argument checks shared by the control laws: one message format, one exception class."""

from __future__ import annotations

import math

import numpy as np

from controllers.law_errors import InvalidParameter
from controllers.protocol import FloatArray


def finite_float(
    value: object, name: str, *, minimum: float | None = None, strict: bool = False
) -> float:
    """Return ``value`` as a finite float, optionally bounded below, or raise.

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name, used in the error message.
    minimum : float, optional
        Lower bound; ``strict=True`` excludes it.
    strict : bool
        Whether the bound is strict (``> minimum``) or not (``>= minimum``).

    Raises
    ------
    InvalidParameter
        If ``value`` is not a real number, is not finite, or violates the bound.
    """
    bound = ""
    if minimum is not None:
        bound = f" {'>' if strict else '>='} {minimum:g}"
    expected = f"a finite float{bound}"
    if isinstance(value, bool):
        raise InvalidParameter(name, expected, value)
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidParameter(name, expected, value) from None
    if not math.isfinite(number):
        raise InvalidParameter(name, expected, value)
    if minimum is not None and (number < minimum or (strict and number == minimum)):
        raise InvalidParameter(name, expected, value)
    return number


def positive_float(value: object, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise :class:`InvalidParameter`."""
    return finite_float(value, name, minimum=0.0, strict=True)


def nonnegative_float(value: object, name: str) -> float:
    """Return ``value`` as a finite float >= 0 or raise :class:`InvalidParameter`."""
    return finite_float(value, name, minimum=0.0)


def finite_vector(value: object, n: int, name: str, *, nonnegative: bool = False) -> FloatArray:
    """Return ``value`` as a finite float vector of shape ``(n,)`` or raise.

    Raises
    ------
    InvalidParameter
        If the shape is not ``(n,)``, an entry is not finite, or (``nonnegative``) negative.
    """
    expected = f"a finite{' non-negative' if nonnegative else ''} array of shape ({n},)"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(name, expected, value) from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, expected, value)
    if nonnegative and np.any(arr < 0):
        raise InvalidParameter(name, expected, value)
    return arr.copy()


def index_in_range(value: object, size: int, name: str) -> int:
    """Return ``value`` as an int in ``[0, size)`` or raise :class:`InvalidParameter`."""
    expected = f"an int in [0, {size})"
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameter(name, expected, value)
    if not 0 <= int(value) < size:
        raise InvalidParameter(name, expected, value)
    return int(value)
