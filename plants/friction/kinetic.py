"""Kinetic friction laws as functions of velocity: Coulomb and viscous.

These are the forms the feedforward compensators use: ``force(v) -> F`` with the sign
convention that the friction force *opposes* the motion, :math:`F(v) = -\\phi(v)`. (The MACHA
regressor in :mod:`plants.friction.stribeck` follows that paper and gives the friction
magnitude with the sign of ``v``; see there.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_fields

FloatArray = NDArray[np.float64]


def coulomb_force(v: ArrayLike, coulomb_force_n: float) -> FloatArray:
    """Coulomb friction :math:`F = -F_c \\operatorname{sgn}(v)` [N], with ``sgn(0) = 0``.

    Parameters
    ----------
    v : array_like
        Sliding velocity [m/s] (or [rad/s] for a joint; then the force is a torque [N·m]).
    coulomb_force_n : float
        Coulomb level :math:`F_c \\ge 0`.

    Examples
    --------
    >>> coulomb_force([-1.0, 0.0, 2.0], 3.0).tolist()
    [3.0, 0.0, -3.0]
    """
    # ``+ 0.0`` turns the -0.0 of sign(0) into 0.0.
    return -coulomb_force_n * np.sign(np.asarray(v, dtype=float)) + 0.0


def viscous_force(v: ArrayLike, coefficient: float) -> FloatArray:
    """Viscous friction :math:`F = -b v` [N] for a coefficient ``b`` [N·s/m].

    Examples
    --------
    >>> viscous_force([2.0], 0.5).tolist()
    [-1.0]
    """
    return -coefficient * np.asarray(v, dtype=float)


@dataclass(frozen=True)
class CoulombFriction:
    """Coulomb friction of constant magnitude ``coulomb_force_n`` [N]."""

    coulomb_force_n: float

    def __post_init__(self) -> None:
        check_fields(self, positive=(), nonnegative=("coulomb_force_n",))

    def force(self, v: ArrayLike) -> FloatArray:
        """Friction force [N] at velocity ``v`` [m/s]; see :func:`coulomb_force`."""
        return coulomb_force(v, self.coulomb_force_n)


@dataclass(frozen=True)
class ViscousFriction:
    """Viscous friction with coefficient ``coefficient_ns_per_m`` [N·s/m]."""

    coefficient_ns_per_m: float

    def __post_init__(self) -> None:
        check_fields(self, positive=(), nonnegative=("coefficient_ns_per_m",))

    def force(self, v: ArrayLike) -> FloatArray:
        """Friction force [N] at velocity ``v`` [m/s]; see :func:`viscous_force`."""
        return viscous_force(v, self.coefficient_ns_per_m)
