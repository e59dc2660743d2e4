"""Gear backlash between a motor and the load it drives (TORA's planetary gearhead).

Two views of the same element:

- the *impact (dead-zone) model* :meth:`GearBacklash.contact_torque`: with relative angle
  :math:`\\delta = \\varphi - \\theta` (motor side minus load side, referred to the output) and
  half-gap :math:`b`, the teeth transmit :math:`\\tau = k\\,\\mathrm{dz}_b(\\delta) + c\\dot\\delta`
  only in contact (:math:`|\\delta| > b`), and never pull (:math:`\\tau` keeps the sign of the
  penetration); free flight inside the gap transmits nothing;
- the *play operator* :func:`play`: the load position of a massless, rigid gear with backlash.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_fields

FloatArray = NDArray[np.float64]


def deadzone(x: ArrayLike, half_width: float) -> FloatArray:
    """Dead zone :math:`\\mathrm{dz}_b(x) = x - b` for x > b, x + b for x < −b, 0 inside.

    Examples
    --------
    >>> deadzone([-2.0, 0.5, 3.0], 1.0).tolist()
    [-1.0, 0.0, 2.0]
    """
    x = np.asarray(x, dtype=float)
    return np.where(x > half_width, x - half_width, np.where(x < -half_width, x + half_width, 0.0))


def play(motor_position: float, previous_load_position: float, half_gap: float) -> float:
    """Play (hysteresis) operator: where a rigid gear with backlash leaves the load.

    The load only moves when the motor pushes it from one side of the gap:
    :math:`\\theta = \\min(\\max(\\theta_{prev}, \\varphi - b), \\varphi + b)`.

    Examples
    --------
    >>> play(0.75, 0.0, 0.25), play(0.125, 0.5, 0.25)
    (0.5, 0.375)
    """
    return min(max(previous_load_position, motor_position - half_gap), motor_position + half_gap)


@dataclass(frozen=True)
class GearBacklash:
    """Backlash with compliant, damped tooth contact.

    Attributes
    ----------
    gap_rad : float
        Total backlash at the output shaft [rad] (the half-gap is ``gap_rad / 2``).
    stiffness_nm_per_rad : float
        Tooth contact stiffness :math:`k` [N·m/rad].
    damping_nms_per_rad : float
        Contact damping :math:`c` [N·m·s/rad].
    """

    gap_rad: float
    stiffness_nm_per_rad: float
    damping_nms_per_rad: float = 0.0

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=("stiffness_nm_per_rad",),
            nonnegative=("gap_rad", "damping_nms_per_rad"),
        )

    def contact_torque(self, relative_angle: ArrayLike, relative_rate: ArrayLike) -> FloatArray:
        """Torque [N·m] the motor side exerts on the load for :math:`\\delta`, :math:`\\dot\\delta`.

        Examples
        --------
        >>> g = GearBacklash(gap_rad=0.02, stiffness_nm_per_rad=1000.0)
        >>> g.contact_torque([0.005, 0.02, -0.02], 0.0).tolist()   # inside, pushing, pulling side
        [0.0, 10.0, -10.0]
        """
        rel = np.asarray(relative_angle, dtype=float)
        rate = np.asarray(relative_rate, dtype=float)
        b = self.gap_rad / 2.0
        raw = self.stiffness_nm_per_rad * deadzone(rel, b) + self.damping_nms_per_rad * rate
        push = np.where(rel > b, np.maximum(raw, 0.0), 0.0)
        pull = np.where(rel < -b, np.minimum(raw, 0.0), 0.0)
        return push + pull
