"""The static Stribeck law in the linear-in-parameters form of the MACHA paper.

With :math:`P = (f_s, f_c, f_v)` and

.. math::

    S(v) = \\Big(e^{-(|v|/v_s)^\\delta}\\operatorname{sgn} v,\\;
    \\big(1 - e^{-(|v|/v_s)^\\delta}\\big)\\operatorname{sgn} v,\\; v\\Big),

the friction *magnitude with the sign of v* is :math:`\\phi(v) = S(v)^T P`: :math:`f_s` at
:math:`v \\to 0^+` (break-away), :math:`f_c + f_v v` at :math:`|v| \\gg v_s`. The MACHA equations
write it on the left-hand side, :math:`D\\ddot q + \\dots + \\phi(\\dot q) = \\tau`, so the force
acting on the body is :math:`-\\phi(v)` (:meth:`StribeckFriction.force`). The regressor form is
what the adaptive compensator estimates :math:`P` with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_fields
from plants.errors import InvalidParameter

FloatArray = NDArray[np.float64]


def stribeck_regressor(v: ArrayLike, v_s: float, delta: float) -> FloatArray:
    """The MACHA Stribeck regressor :math:`S(v)`, vectorised.

    Parameters
    ----------
    v : array_like, any shape
        Velocity [m/s] or [rad/s].
    v_s : float
        Stribeck velocity (> 0), same unit as ``v``.
    delta : float
        Shape exponent :math:`\\delta > 0` (2 is the Gaussian shape).

    Returns
    -------
    ndarray, shape ``v.shape + (3,)``
        :math:`(e^{-(|v|/v_s)^\\delta}\\operatorname{sgn} v,
        (1 - e^{-(|v|/v_s)^\\delta})\\operatorname{sgn} v, v)`; so ``S(v) @ (f_s, f_c, f_v)`` is
        the friction magnitude with the sign of ``v``.

    Examples
    --------
    >>> import numpy as np
    >>> S = stribeck_regressor([0.0, 0.01], v_s=0.01, delta=2.0)
    >>> S.shape
    (2, 3)
    >>> np.round(S[1], 6).tolist()   # e^{-1} = 0.367879
    [0.367879, 0.632121, 0.01]
    """
    if not (np.isfinite(v_s) and v_s > 0):
        raise InvalidParameter("stribeck_regressor", "v_s", v_s, "> 0 and finite")
    if not (np.isfinite(delta) and delta > 0):
        raise InvalidParameter("stribeck_regressor", "delta", delta, "> 0 and finite")
    v = np.asarray(v, dtype=float)
    sgn = np.sign(v)
    e = np.exp(-((np.abs(v) / v_s) ** delta))
    return np.stack([e * sgn, (1.0 - e) * sgn, v], axis=-1)


@dataclass(frozen=True)
class StribeckFriction:
    """Stribeck friction with stiction level ``f_s``, Coulomb ``f_c``, viscous ``f_v``.

    Attributes
    ----------
    f_s : float
        Break-away (static) level [N] or [N·m], ``>= f_c``.
    f_c : float
        Coulomb level at high speed [N].
    f_v : float
        Viscous coefficient [N·s/m].
    v_s : float
        Stribeck velocity [m/s].
    delta : float
        Shape exponent.
    """

    f_s: float
    f_c: float
    f_v: float
    v_s: float
    delta: float = 2.0

    def __post_init__(self) -> None:
        check_fields(self, positive=("v_s", "delta"), nonnegative=("f_s", "f_c", "f_v"))
        if self.f_s < self.f_c:
            raise InvalidParameter(type(self).__name__, "f_s", self.f_s, f">= f_c = {self.f_c}")

    @property
    def parameters(self) -> FloatArray:
        """:math:`P = (f_s, f_c, f_v)`, the vector the regressor multiplies."""
        return np.array([self.f_s, self.f_c, self.f_v])

    def regressor(self, v: ArrayLike) -> FloatArray:
        """:math:`S(v)`, shape ``v.shape + (3,)``; see :func:`stribeck_regressor`."""
        return stribeck_regressor(v, self.v_s, self.delta)

    def magnitude(self, v: ArrayLike) -> FloatArray:
        """:math:`\\phi(v) = S(v)^T P`: friction with the sign of ``v`` (MACHA's convention)."""
        return self.regressor(v) @ self.parameters

    def force(self, v: ArrayLike) -> FloatArray:
        """The kinetic friction force on the body, :math:`-\\phi(v)` [N]."""
        return -self.magnitude(v)

    def kinetic_level(self, speed: ArrayLike) -> FloatArray:
        """Dry (non-viscous) friction level at ``speed >= 0``:
        :math:`f_c + (f_s - f_c) e^{-(s/v_s)^\\delta}`."""
        s = np.abs(np.asarray(speed, dtype=float))
        return self.f_c + (self.f_s - self.f_c) * np.exp(-((s / self.v_s) ** self.delta))
