"""Model-based friction-compensation feedforward.

The command added to the MPC's is

.. math::

    u_{ff}(v) = \\frac{κ · β(v) · \\big(−F(v)\\big)}{k_u} + a_d \\sin(2π f_d t),

with ``F(v)`` the kinetic friction force acting on the body at velocity ``v`` (a
:mod:`plants.friction` model's ``force``, or any callable), ``κ ∈ [0, 1.5]`` the
(under-)compensation factor, ``β(v) = min(1, |v| / v_band)`` a low-velocity band that scales
the compensation to zero at rest (TORA paper: ``κ = 0.9``, ``v_band = 0.035 m/s``, to avoid
over-compensation limit cycles), ``k_u`` the actuator gain [N per actuator unit] (e.g. the
pendulum amplifier's N/V) and an optional dither of amplitude ``a_d`` [actuator units] and
frequency ``f_d`` [Hz].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mpc.errors import InvalidParameter, NonFiniteInput

FrictionForce = Callable[[float], float]


def _as_force_function(model: object) -> FrictionForce:
    force = getattr(model, "force", None)
    if callable(force):
        return lambda v: float(np.asarray(force(v), dtype=float))
    if callable(model):
        return lambda v: float(np.asarray(model(v), dtype=float))
    raise InvalidParameter(
        "friction", "a callable F(v) [N] or an object with .force(v) (plants.friction)", model
    )


@dataclass(frozen=True)
class Dither:
    """Sinusoidal dither ``a sin(2π f t)``.

    Attributes
    ----------
    amplitude : float
        [actuator units], ≥ 0.
    frequency_hz : float
        > 0 [Hz].
    """

    amplitude: float
    frequency_hz: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.amplitude) and self.amplitude >= 0):
            raise InvalidParameter("Dither.amplitude", "a finite value ≥ 0", self.amplitude)
        if not (np.isfinite(self.frequency_hz) and self.frequency_hz > 0):
            raise InvalidParameter(
                "Dither.frequency_hz", "a finite value > 0 [Hz]", self.frequency_hz
            )

    def value(self, t: float) -> float:
        """Dither at time ``t`` [s]."""
        return self.amplitude * float(np.sin(2.0 * np.pi * self.frequency_hz * t))


class FrictionFeedforward:
    """Friction compensation ``u_ff(v, t)`` in actuator units (see the module docstring).

    Parameters
    ----------
    friction : callable or plants.friction model
        ``F(v)`` [N] (or [N·m]), the friction acting on the body (opposing motion), or an object
        with a ``force(v)`` method such as ``plants.friction.CoulombFriction``.
    compensation : float
        κ, fraction of the modelled force to cancel (0 ≤ κ ≤ 1.5; TORA paper 0.9 for the cart,
        1.5 for the arm).
    velocity_band : float
        ``v_band`` ≥ 0 [m/s]: below it the compensation is scaled linearly to zero
        (0 disables the band).
    actuator_gain : float
        ``k_u`` > 0 [N per actuator unit]; 1 when the actuator input is the force itself.
    dither : Dither, optional
    limit : float, optional
        Bound on ``|u_ff|`` [actuator units].

    Examples
    --------
    >>> ff = FrictionFeedforward(lambda v: -4.0 * np.sign(v), compensation=0.9,
    ...                          velocity_band=0.035, actuator_gain=2.0)
    >>> round(ff.command(0.1), 6), round(ff.command(-0.0175), 6), ff.command(0.0)
    (1.8, -0.9, 0.0)
    """

    def __init__(
        self,
        friction: object,
        *,
        compensation: float = 1.0,
        velocity_band: float = 0.0,
        actuator_gain: float = 1.0,
        dither: Dither | None = None,
        limit: float | None = None,
    ) -> None:
        self._force = _as_force_function(friction)
        if not (np.isfinite(compensation) and 0.0 <= compensation <= 1.5):
            raise InvalidParameter("compensation", "a factor in [0, 1.5]", compensation)
        if not (np.isfinite(velocity_band) and velocity_band >= 0):
            raise InvalidParameter("velocity_band", "a finite speed ≥ 0 [m/s]", velocity_band)
        if not (np.isfinite(actuator_gain) and actuator_gain > 0):
            raise InvalidParameter("actuator_gain", "a finite gain > 0 [N/unit]", actuator_gain)
        if limit is not None and not (np.isfinite(limit) and limit > 0):
            raise InvalidParameter("limit", "None or a finite bound > 0", limit)
        self.compensation = float(compensation)
        self.velocity_band = float(velocity_band)
        self.actuator_gain = float(actuator_gain)
        self.dither = dither
        self.limit = limit

    def band_factor(self, v: float) -> float:
        """β(v) = min(1, |v| / v_band) (1 without a band)."""
        if self.velocity_band == 0.0:
            return 1.0
        return min(1.0, abs(v) / self.velocity_band)

    def force(self, v: float) -> float:
        """The compensating force ``κ β(v) (−F(v))`` [N] (before the actuator gain)."""
        if not np.isfinite(v):
            raise NonFiniteInput("v", v)
        f = -self.compensation * self.band_factor(v) * self._force(v)
        return f if np.isfinite(f) else 0.0

    def command(self, v: float, t: float = 0.0) -> float:
        """``u_ff`` [actuator units] at velocity ``v`` [m/s] and time ``t`` [s]; always finite."""
        u = self.force(v) / self.actuator_gain
        if self.dither is not None:
            u += self.dither.value(t)
        if self.limit is not None:
            u = min(self.limit, max(-self.limit, u))
        return float(u)
