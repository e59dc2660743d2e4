"""The LuGre dynamic friction model (Canudas de Wit, Olsson, Åström & Lischinsky, 1995).

The contact is a set of elastic bristles with mean deflection :math:`z` [m]:

.. math::

    \\dot z = v - \\frac{\\sigma_0 |v|}{g(v)} z, \\qquad
    g(v) = F_c + (F_s - F_c) e^{-(v/v_s)^2},

    F = -\\big(\\sigma_0 z + \\sigma_1 \\dot z + \\sigma_2 v\\big),

(the force on the body opposes the motion). At constant velocity the bristle state settles at
:math:`z_{ss} = g(v)\\operatorname{sgn}(v)/\\sigma_0`, and the force becomes the Stribeck curve
:math:`-(g(v)\\operatorname{sgn} v + \\sigma_2 v)`. Presliding: for small forces the body moves
elastically by :math:`F/\\sigma_0` instead of sticking rigidly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_fields
from plants.errors import InvalidParameter

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LuGreFriction:
    """Parameters of the LuGre model.

    Attributes
    ----------
    sigma0 : float
        Bristle stiffness [N/m].
    sigma1 : float
        Bristle damping [N·s/m].
    sigma2 : float
        Viscous coefficient [N·s/m].
    coulomb_force_n : float
        :math:`F_c` [N].
    breakaway_force_n : float
        :math:`F_s \\ge F_c` [N].
    stribeck_velocity_m_s : float
        :math:`v_s` [m/s].
    """

    sigma0: float
    sigma1: float
    sigma2: float
    coulomb_force_n: float
    breakaway_force_n: float
    stribeck_velocity_m_s: float

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=("sigma0", "coulomb_force_n", "stribeck_velocity_m_s"),
            nonnegative=("sigma1", "sigma2", "breakaway_force_n"),
        )
        if self.breakaway_force_n < self.coulomb_force_n:
            raise InvalidParameter(
                type(self).__name__,
                "breakaway_force_n",
                self.breakaway_force_n,
                f">= coulomb_force_n = {self.coulomb_force_n}",
            )

    def stribeck_level(self, v: ArrayLike) -> FloatArray:
        """:math:`g(v)` [N], the steady sliding friction level."""
        v = np.asarray(v, dtype=float)
        fc, fs = self.coulomb_force_n, self.breakaway_force_n
        return fc + (fs - fc) * np.exp(-((v / self.stribeck_velocity_m_s) ** 2))

    def bristle_rate(self, z: ArrayLike, v: ArrayLike) -> FloatArray:
        """:math:`\\dot z` [m/s] for bristle deflection ``z`` [m] at velocity ``v`` [m/s]."""
        z, v = np.asarray(z, dtype=float), np.asarray(v, dtype=float)
        return v - self.sigma0 * np.abs(v) / self.stribeck_level(v) * z

    def force(self, z: ArrayLike, v: ArrayLike) -> FloatArray:
        """Friction force on the body [N] for bristle state ``z`` and velocity ``v``."""
        z, v = np.asarray(z, dtype=float), np.asarray(v, dtype=float)
        return -(self.sigma0 * z + self.sigma1 * self.bristle_rate(z, v) + self.sigma2 * v)

    def steady_state_bristle(self, v: ArrayLike) -> FloatArray:
        """:math:`z_{ss}(v) = g(v)\\operatorname{sgn}(v)/\\sigma_0` [m]."""
        v = np.asarray(v, dtype=float)
        return self.stribeck_level(v) * np.sign(v) / self.sigma0

    def steady_state_force(self, v: ArrayLike) -> FloatArray:
        """Kinetic friction at constant velocity, :math:`-(g(v)\\operatorname{sgn} v + \\sigma_2 v)`
        [N]: the feedforward form ``force(v) -> F``."""
        v = np.asarray(v, dtype=float)
        return -(self.stribeck_level(v) * np.sign(v) + self.sigma2 * v)


@dataclass
class LuGreState:
    """A LuGre contact with its bristle state, advanced with the body's velocity.

    The bristle equation is stiff (rate :math:`\\sigma_0|v|/g(v)`); :meth:`advance` integrates
    it exactly for ``v`` held over the step (it is linear in ``z`` then), so any step is stable.

    Examples
    --------
    >>> c = LuGreState(LuGreFriction(1e5, 300.0, 0.4, 3.0, 4.0, 0.01))
    >>> for _ in range(1000):
    ...     f = c.advance(0.1, 1e-3)
    >>> round(float(f), 4)   # the steady Stribeck value at 0.1 m/s: -(3 + 0.4*0.1)
    -3.04
    """

    model: LuGreFriction
    z: float = 0.0

    def advance(self, v: float, dt: float) -> float:
        """Advance the bristle state by ``dt`` [s] at velocity ``v`` and return the force [N]."""
        rate = self.model.sigma0 * abs(v) / float(self.model.stribeck_level(v))
        if rate > 0.0:
            z_ss = v / rate
            self.z = z_ss + (self.z - z_ss) * float(np.exp(-rate * dt))
        else:
            self.z = self.z + v * dt
        return float(self.model.force(self.z, v))
