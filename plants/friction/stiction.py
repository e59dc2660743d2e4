"""Stiction: the Karnopp stick–slip model for a single sliding body.

Karnopp's model keeps a body stuck while its velocity is inside a small band
:math:`|v| < \\Delta v` and the applied (non-friction) force is below the break-away force
:math:`F_s`: friction then cancels the applied force exactly. Outside the band it is the
kinetic friction :math:`-F_c\\operatorname{sgn}(v) - b v`. The rigs' simulator uses the exact
switched version of the same law (:mod:`plants.stick_slip`, velocity held at *exactly* zero
with zero-crossing location), which needs no band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_fields
from plants.errors import InvalidParameter

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class KarnoppFriction:
    """Coulomb + viscous friction with stiction (Karnopp 1985).

    Attributes
    ----------
    coulomb_force_n : float
        Kinetic level :math:`F_c` [N].
    breakaway_force_n : float
        Static level :math:`F_s \\ge F_c` [N].
    viscous_ns_per_m : float
        Viscous coefficient :math:`b` [N·s/m].
    velocity_band_m_s : float
        Half-width :math:`\\Delta v` of the stick band [m/s].
    """

    coulomb_force_n: float
    breakaway_force_n: float
    viscous_ns_per_m: float = 0.0
    velocity_band_m_s: float = 1e-4

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=("velocity_band_m_s",),
            nonnegative=("coulomb_force_n", "breakaway_force_n", "viscous_ns_per_m"),
        )
        if self.breakaway_force_n < self.coulomb_force_n:
            raise InvalidParameter(
                type(self).__name__,
                "breakaway_force_n",
                self.breakaway_force_n,
                f">= coulomb_force_n = {self.coulomb_force_n}",
            )

    def kinetic_force(self, v: ArrayLike) -> FloatArray:
        """Sliding friction :math:`-F_c\\operatorname{sgn}(v) - b v` [N] (feedforward form)."""
        v = np.asarray(v, dtype=float)
        return -self.coulomb_force_n * np.sign(v) - self.viscous_ns_per_m * v

    def force(self, v: ArrayLike, applied_force_n: ArrayLike) -> FloatArray:
        """Karnopp friction force [N] at velocity ``v`` under the applied force.

        Parameters
        ----------
        v : array_like
            Velocity [m/s].
        applied_force_n : array_like
            Sum of all other forces on the body [N] (broadcast against ``v``).

        Returns
        -------
        ndarray
            Inside the band: :math:`-\\operatorname{sat}_{F_s}(F_a)` (cancels the applied force up
            to break-away, then opposes it with :math:`F_s`); outside: the kinetic force.

        Examples
        --------
        >>> k = KarnoppFriction(coulomb_force_n=3.0, breakaway_force_n=4.0)
        >>> k.force(0.0, [2.0, 5.0]).tolist()   # holds 2 N; 5 N exceeds break-away
        [-2.0, -4.0]
        """
        v, fa = np.broadcast_arrays(np.asarray(v, float), np.asarray(applied_force_n, float))
        stuck = np.abs(v) < self.velocity_band_m_s
        static = -np.clip(fa, -self.breakaway_force_n, self.breakaway_force_n)
        return np.where(stuck, static, self.kinetic_force(v))

    def sticks(self, applied_force_n: ArrayLike) -> NDArray[np.bool_]:
        """True where a body at rest stays at rest: :math:`|F_a| \\le F_s`."""
        return np.abs(np.asarray(applied_force_n, dtype=float)) <= self.breakaway_force_n
