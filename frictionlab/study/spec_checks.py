"""Checks of a study spec against its rig, made when the spec is loaded (before any task).

A spec can name only existing parameters and still describe runs that cannot start: an initial
state of the wrong length, or a parameter spread that reaches outside the parameter's static
bounds (a negative friction force, a zero mass). Every task would then fail the same way after
the designs have been computed; these checks refuse the spec instead, naming the key.

The bounds are the rig's own: each reachable end of a spread is put into the rig's parameter
dataclass alone (the other parameters nominal) and a :class:`plants.errors.InvalidParameter`
raised for that very field, with a bound that names no other parameter, refuses it. Bounds
between parameters (``breakaway_force_n >= coulomb_force_n``) depend on the joint draw and are
left to the runs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

from frictionlab.study.distributions import (
    Choice,
    Entry,
    Fixed,
    Grid,
    LogNormal,
    Normal,
    Uniform,
)
from frictionlab.study.errors import SpecError

#: An untruncated normal is checked at mean ± this many standard deviations (a draw beyond has
#: probability 6e-5; within, a run that cannot start is likely enough to refuse the spec).
NORMAL_REACH_STD = 4.0


def check_x0(x0: tuple[float, ...] | None, rig_name: str, rig: Any) -> None:
    """Refuse ``scenario.x0`` unless it has one entry per state of ``rig``.

    Raises
    ------
    SpecError
        Key ``scenario.x0``, with the rig's state names, the expected and the received length.
    """
    if x0 is None:
        return
    n = int(rig.n_states)
    if len(x0) != n:
        raise SpecError(
            "scenario.x0",
            f"expected {n} entries for rig {rig_name!r} ({', '.join(rig.state_names)}); "
            f"got {len(x0)}: {list(x0)}",
        )


def _reach(entry: Entry) -> tuple[str, Iterable[Any]]:
    """A description of ``entry`` and the values at the ends of what it can draw."""
    if isinstance(entry, Fixed):
        return f"the value {entry.value:g}", (entry.value,)
    if isinstance(entry, Uniform):
        return f"uniform on [{entry.low:g}, {entry.high:g}]", (entry.low, entry.high)
    if isinstance(entry, Normal):
        low = max(entry.low, entry.mean - NORMAL_REACH_STD * entry.std)
        high = min(entry.high, entry.mean + NORMAL_REACH_STD * entry.std)
        what = f"normal(mean={entry.mean:g}, std={entry.std:g})"
        if math.isfinite(entry.low) or math.isfinite(entry.high):
            what += f" truncated to [{entry.low:g}, {entry.high:g}]"
        else:
            what += f" (checked at mean ± {NORMAL_REACH_STD:g} std)"
        return what, (low, entry.mean, high)
    if isinstance(entry, LogNormal):
        return f"lognormal(median={entry.median:g})", (entry.median,)
    if isinstance(entry, Choice | Grid):
        kind = "grid" if isinstance(entry, Grid) else "choice"
        return f"{kind} {list(entry.values)}", entry.values
    return repr(entry), ()


def check_parameter_bounds(parameters: Mapping[str, Entry], rig: Any) -> None:
    """Refuse a parameter spread that reaches outside the parameter's static bounds.

    Parameters
    ----------
    parameters : mapping of str to Entry
        The spec's ``[parameters]`` (already parsed).
    rig : plants.Rig
        The nominal rig; its ``params`` dataclass validates a value in ``__post_init__``.

    Raises
    ------
    SpecError
        Key ``parameters.<name>``: the spread, the value that is out of bounds and the bound.
    """
    from plants.errors import InvalidParameter

    nominal = rig.params
    fields = {f.name for f in dataclasses.fields(nominal)}
    for key, entry in parameters.items():
        if key not in fields:
            continue
        others = fields - {key}
        what, values = _reach(entry)
        for value in values:
            if isinstance(value, bool) or not isinstance(value, int | float):
                continue
            try:
                dataclasses.replace(nominal, **{key: float(value)})
            except InvalidParameter as exc:
                if exc.field != key or any(name in exc.expected for name in others):
                    continue  # a bound between parameters: depends on the joint draw
                raise SpecError(
                    f"parameters.{key}",
                    f"{what} reaches {value:g}, outside the parameter's bound: "
                    f"{key} must be {exc.expected}",
                ) from exc
