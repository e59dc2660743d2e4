"""The soft-limit table of a rig, and device faults told in its words.

A device's :class:`hw_io.messages.FaultReport` ``SOFT_LIMIT`` carries only the index of the
limit (``channel``) and the offending value. By convention (the emulator's firmware, and what a
rig's firmware is to implement) the limits are the rig's :attr:`plants.Rig.state_limits` in the
order of their state names, sorted: for the pendulum ``0: alpha``, ``1: x``. The host uses the
same table, built from the rig's default parameters, to say which state left which range.
"""

from __future__ import annotations

import math
from typing import Any

from hw_io.device_safety import SoftLimit

#: What to do when the device refuses to arm because a state is outside its soft limit.
ARM_REFUSED_SOFT_LIMIT_HINT = (
    "the device refuses to arm while a state is outside its soft limit: bring the rig back "
    "inside it (a pendulum that fell after the last run's disarm is lifted upright and held "
    "still) and arm again; an emulator started with hold_after_disarm=False (frictionlab "
    "emulate --no-hold-after-disarm) lets the rig fall after a disarm: restart it"
)


def soft_limits_of(plant: Any) -> tuple[SoftLimit, ...]:
    """The soft limits of ``plant`` (a :class:`plants.Rig`), sorted by state name.

    Examples
    --------
    >>> import plants
    >>> [(s.state_name, s.state_index, s.unit) for s in soft_limits_of(plants.CartPendulum())]
    [('alpha', 0, 'rad'), ('x', 2, 'm')]
    """
    names = tuple(plant.state_names)
    units = tuple(getattr(plant, "state_units", ("",) * len(names)))
    return tuple(
        SoftLimit(names.index(name), name, float(lo), float(hi), units[names.index(name)])
        for name, (lo, hi) in sorted(plant.state_limits.items())
    )


def rig_soft_limits(rig: str) -> tuple[SoftLimit, ...] | None:
    """The soft-limit table of rig ``rig`` with its default parameters; ``None`` if unknown."""
    try:
        import plants  # only when a fault is to be told: the host does not need the models

        return soft_limits_of(plants.get_rig(rig))
    except Exception:  # an unknown rig (another firmware's name): no table to tell it with
        return None


def soft_limit_of_fault(rig: str, channel: int) -> SoftLimit | None:
    """The limit ``channel`` of a ``SOFT_LIMIT`` report from rig ``rig``, if it is known."""
    table = rig_soft_limits(rig)
    if table is None or not 0 <= channel < len(table):
        return None
    return table[channel]


def describe_soft_limit(limit: SoftLimit, value: float) -> str:
    """``"alpha = 3.63 rad outside ±0.262 rad"``: the state, its value and its range.

    Examples
    --------
    >>> describe_soft_limit(SoftLimit(0, "alpha", -0.2618, 0.2618, "rad"), 3.63395)
    'alpha = 3.63 rad outside ±0.262 rad'
    >>> describe_soft_limit(SoftLimit(0, "e", -0.02, 0.03, "m"), 0.031)
    'e = 0.031 m outside [-0.02, 0.03] m'
    """
    unit = f" {limit.unit}" if limit.unit else ""
    if math.isclose(-limit.lo, limit.hi, rel_tol=1e-9):
        span = f"±{limit.hi:.3g}{unit}"
    else:
        span = f"[{limit.lo:.3g}, {limit.hi:.3g}]{unit}"
    return f"{limit.state_name} = {value:.3g}{unit} outside {span}"
