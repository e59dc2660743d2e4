r"""The TORA arm's low-level friction compensation (Pavlov et al., Section IV-B, eq. 9).

The paper drives the arm with :math:`T = T_u + \hat T_f(\dot\theta)`, where :math:`\hat T_f` is
the identified arm friction torque (motor, gearhead and shaft bearings) scaled by 1.5: "for this
friction compensation in the rotating arm the controller has a better performance", explained by
gearhead friction that grows with the transmitted torque. The cart's low-level loop (90 %
friction compensation fading below 0.035 m/s, cogging compensation, virtual spring and
disturbance) is part of the plant model :class:`plants.Tora` ``variant="hbridge"``, because on
the rig it sits below the TORA's input; only the arm compensation acts on the TORA input T_u,
so it lives here as a wrapper around the regulator.

We write the identified torque as :math:`T_c\,\mathrm{sat}(\dot\theta/\dot\theta_{band}) +
b\,\dot\theta` (Coulomb plus viscous, the shape of the paper's Fig. 7). The small linear band
keeps the compensation from switching on sensor noise at rest.
"""

from __future__ import annotations

import numpy as np

from controllers._checks import nonnegative_float, positive_float
from controllers.errors import NonFiniteCommand
from controllers.protocol import Controller, FloatArray, check_measurement

#: The paper's over-compensation factor of the arm friction torque.
PAPER_ARM_COMPENSATION_SCALE = 1.5


class ArmFrictionCompensation:
    r"""Add the scaled arm friction torque to a TORA controller's command.

    .. math::

        T = T_u + s\,\big(T_c\,\mathrm{sat}(\dot\theta/\dot\theta_{band}) + b\,\dot\theta\big)

    Parameters
    ----------
    inner : Controller
        The TORA controller producing T_u [N·m] from y = (e, ė, θ, θ̇).
    coulomb_nm : float
        Identified Coulomb level T_c [N·m] of the arm friction (>= 0).
    viscous_nms_per_rad : float
        Identified viscous slope b [N·m·s/rad] (>= 0).
    scale : float
        s, 1.5 in the paper (> 0).
    band_rad_s : float
        θ̇_band [rad/s] >= 0; 0 gives a pure sign.

    Examples
    --------
    >>> from controllers.tora_regulator import ToraOutputRegulator
    >>> reg = ToraOutputRegulator(w0=[0.0, 15.0], sample_time=0.001, switch_on_time_s=1e9)
    >>> comp = ArmFrictionCompensation(reg, 0.8, 0.35)
    >>> round(float(comp.step(0.0, [0.0, 0.0, 0.0, 1.0])[0]), 6)   # −1.9 + 1.5·(0.8 + 0.35)
    -0.175
    """

    n_outputs = 4
    n_inputs = 1

    def __init__(
        self,
        inner: Controller,
        coulomb_nm: float,
        viscous_nms_per_rad: float,
        *,
        scale: float = PAPER_ARM_COMPENSATION_SCALE,
        band_rad_s: float = 0.01,
    ) -> None:
        self.inner = inner
        self.sample_time = positive_float(getattr(inner, "sample_time", None), "inner.sample_time")
        self.coulomb_nm = nonnegative_float(coulomb_nm, "coulomb_nm")
        self.viscous_nms_per_rad = nonnegative_float(viscous_nms_per_rad, "viscous_nms_per_rad")
        self.scale = positive_float(scale, "scale")
        self.band_rad_s = nonnegative_float(band_rad_s, "band_rad_s")

    def reset(self) -> None:
        """Reset the wrapped controller."""
        self.inner.reset()

    def compensation_nm(self, theta_dot: float) -> float:
        """The added torque s·T̂_f(θ̇) [N·m] for an arm velocity [rad/s]."""
        if self.band_rad_s > 0:
            direction = min(max(theta_dot / self.band_rad_s, -1.0), 1.0)
        else:
            direction = float(np.sign(theta_dot))
        return self.scale * (self.coulomb_nm * direction + self.viscous_nms_per_rad * theta_dot)

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """T_u of the inner controller plus the compensation, shape (1,)."""
        meas = check_measurement(y, self.n_outputs)
        u = np.array(self.inner.step(t, meas), dtype=float).reshape(-1)
        if not np.all(np.isfinite(u)):
            raise NonFiniteCommand(type(self.inner).__name__, u)
        return u + self.compensation_nm(meas[3])
