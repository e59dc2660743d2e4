"""Argument checks shared by the viz modules."""

from __future__ import annotations

from viz.errors import BadArgument


def check_positive(argument: str, value: float) -> float:
    """Return ``value`` as a float if it is a positive finite number, else raise.

    Raises
    ------
    BadArgument
        Naming ``argument``.
    """
    v = float(value)
    if not (v > 0 and v < float("inf")):
        raise BadArgument(argument, "a positive finite number", value)
    return v
