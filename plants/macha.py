"""MACHA: a cart rolling on a beam tilted by a belt drive (Lucet, Liu, Mechbal & Vergé, ENSAM).

Every number of the rig, with its source or the reason for our assumption, is in
:class:`MachaParams`.

Model (the paper's Section II). With :math:`q = (x, \\theta)`, :math:`x` the cart position along
the beam measured from the pivot A and :math:`\\theta` the beam angle,

.. math::

    D(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) + F(\\dot q) = (F_d,\\; d F_2 \\cos\\theta),

    D = \\begin{bmatrix} M_5 & -M_5 h \\\\ -M_5 h & M_5 (x^2 + h^2) + J \\end{bmatrix},\\quad
    C\\dot q = \\begin{bmatrix} -M_5 x \\dot\\theta^2 \\\\ 2 M_5 x \\dot x \\dot\\theta
    \\end{bmatrix},

    g(q) = g \\begin{bmatrix} M_5 \\sin\\theta \\\\
    M_5 x \\cos\\theta - M_5 h \\sin\\theta + M_3 L_1 \\cos\\theta \\end{bmatrix},

with Stribeck friction on both joints, :math:`F(v) = S(v)^T (f_s, f_c, f_v)`
(:func:`plants.friction.stribeck_regressor`). :math:`F_d` is an external force on the cart
along the beam (our addition; zero in the paper). Energy without friction and input:
:math:`E = \\tfrac12\\dot q^T D \\dot q + g M_5 (x\\sin\\theta + h\\cos\\theta)
+ g M_3 L_1 \\sin\\theta`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from plants import _ops
from plants._validation import FloatArray, as_vector, check_fields
from plants.errors import InvalidParameter
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorSuite

_PAPER = "Lucet et al., MACHA paper Table 1 (seeds/001)"
_STRIBECK = "assumption (identified by a genetic algorithm in the paper, values not given): "


@dataclass(frozen=True)
class MachaParams:
    """Physical parameters of MACHA (SI units)."""

    h_m: float = field(
        default=0.10, metadata={"source": f"{_PAPER}: cart centre of mass above beam", "unit": "m"}
    )
    d_m: float = field(
        default=1.44, metadata={"source": f"{_PAPER}: distance A to B (drive lever)", "unit": "m"}
    )
    gravity_m_s2: float = field(default=9.81, metadata={"source": _PAPER, "unit": "m/s^2"})
    beam_length_m: float = field(
        default=2.20, metadata={"source": f"{_PAPER}: overall beam length", "unit": "m"}
    )
    L1_m: float = field(
        default=0.72, metadata={"source": f"{_PAPER}: A to beam centre of mass", "unit": "m"}
    )
    beam_mass_kg: float = field(default=18.00, metadata={"source": f"{_PAPER}: M3", "unit": "kg"})
    cart_mass_kg: float = field(default=2.86, metadata={"source": f"{_PAPER}: M5", "unit": "kg"})
    beam_inertia_kgm2: float = field(
        default=29.04, metadata={"source": f"{_PAPER}: J", "unit": "kg*m^2"}
    )
    force_limit_n: float = field(
        default=350.0, metadata={"source": "MACHA paper: |F2| <= 350 N", "unit": "N"}
    )
    angle_limit_rad: float = field(
        default=0.5, metadata={"source": "MACHA paper: |theta| <= 0.5 rad", "unit": "rad"}
    )
    cart_fs_n: float = field(
        default=1.5,
        metadata={
            "source": _STRIBECK + "break-away of a wheeled 2.86 kg cart on a rail",
            "unit": "N",
        },
    )
    cart_fc_n: float = field(
        default=1.0, metadata={"source": _STRIBECK + "2/3 of the break-away", "unit": "N"}
    )
    cart_fv_ns_per_m: float = field(
        default=0.5, metadata={"source": _STRIBECK + "light rolling damping", "unit": "N*s/m"}
    )
    cart_vs_m_s: float = field(
        default=0.02, metadata={"source": _STRIBECK + "typical Stribeck speed", "unit": "m/s"}
    )
    cart_delta: float = field(
        default=2.0, metadata={"source": _STRIBECK + "Gaussian Stribeck shape", "unit": "1"}
    )
    beam_fs_nm: float = field(
        default=8.0,
        metadata={
            "source": _STRIBECK + "pivot bearing + belt, ~6 % of the gravity torque",
            "unit": "N*m",
        },
    )
    beam_fc_nm: float = field(
        default=5.0, metadata={"source": _STRIBECK + "5/8 of the break-away", "unit": "N*m"}
    )
    beam_fv_nms_per_rad: float = field(
        default=2.0, metadata={"source": _STRIBECK + "belt drive damping", "unit": "N*m*s/rad"}
    )
    beam_vs_rad_s: float = field(
        default=0.01, metadata={"source": _STRIBECK + "typical Stribeck speed", "unit": "rad/s"}
    )
    beam_delta: float = field(
        default=2.0, metadata={"source": _STRIBECK + "Gaussian Stribeck shape", "unit": "1"}
    )

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=(
                "d_m",
                "gravity_m_s2",
                "beam_length_m",
                "beam_mass_kg",
                "cart_mass_kg",
                "beam_inertia_kgm2",
                "force_limit_n",
                "angle_limit_rad",
                "cart_vs_m_s",
                "cart_delta",
                "beam_vs_rad_s",
                "beam_delta",
            ),
            nonnegative=(
                "h_m",
                "L1_m",
                "cart_fs_n",
                "cart_fc_n",
                "cart_fv_ns_per_m",
                "beam_fs_nm",
                "beam_fc_nm",
                "beam_fv_nms_per_rad",
            ),
        )
        for fs, fc in (("cart_fs_n", "cart_fc_n"), ("beam_fs_nm", "beam_fc_nm")):
            if getattr(self, fs) < getattr(self, fc):
                raise InvalidParameter(
                    type(self).__name__, fs, getattr(self, fs), f">= {fc} = {getattr(self, fc)}"
                )
        if self.angle_limit_rad >= math.pi / 2:
            raise InvalidParameter(
                type(self).__name__, "angle_limit_rad", self.angle_limit_rad, "< pi/2"
            )


@dataclass(frozen=True)
class MachaGeometry:
    """Sizes for drawing MACHA [m]; the beam spans ``x`` in ``[0, beam_length_m]`` from A."""

    beam_length_m: float
    drive_lever_m: float
    cart_height_m: float
    cart_size_m: tuple[float, float, float] = (0.20, 0.12, 0.10)


class Macha(Rig):
    """Cart on a tilting beam, actuated through the beam only (underactuated).

    Parameters
    ----------
    params : MachaParams, optional
        Parameter set.

    Notes
    -----
    States ``(x, theta, x_dot, theta_dot)`` [m, rad, m/s, rad/s]; input ``F2`` [N] (drive force
    at B, torque :math:`d F_2 \\cos\\theta`), saturating at ±350 N; disturbance ``F_d`` [N] on the
    cart along the beam; outputs the full state. We assume A is at the beam's end, so the
    cart's travel is ``0 <= x <= L`` (the paper starts "mid-beam" and moves 0.8 m, then in the
    experiment from 0.22 m by 1 m; both fit). :meth:`linearize` keeps the viscous ``f_v`` terms
    and drops the Coulomb/stiction part of the Stribeck law.

    Examples
    --------
    >>> rig = Macha()
    >>> x0 = rig.default_x0
    >>> u0 = [rig.holding_force(x0)]
    >>> bool(abs(rig.dynamics(0, x0, u0)).max() < 1e-12)
    True
    """

    name: ClassVar[str] = "macha"
    state_names = ("x", "theta", "x_dot", "theta_dot")
    state_units = ("m", "rad", "m/s", "rad/s")
    input_names = ("F2",)
    input_units = ("N",)
    disturbance_names = ("F_d",)
    disturbance_units = ("N",)
    output_names = ("x", "theta", "x_dot", "theta_dot")
    output_units = ("m", "rad", "m/s", "rad/s")
    q_index = (0, 1)
    v_index = (2, 3)
    friction_coordinates = (0, 1)
    friction_joint_names = ("cart", "beam")
    output_state_index = (0, 1, 2, 3)

    def __init__(self, params: MachaParams | None = None) -> None:
        p = params if params is not None else MachaParams()
        if not isinstance(p, MachaParams):
            raise TypeError(f"params must be MachaParams; got {type(p).__name__}")
        super().__init__(p)
        self.input_limits = (np.array([-p.force_limit_n]), np.array([p.force_limit_n]))
        self.state_limits = {
            "x": (0.0, p.beam_length_m),
            "theta": (-p.angle_limit_rad, p.angle_limit_rad),
        }
        self.geometry = MachaGeometry(p.beam_length_m, p.d_m, p.h_m)

    def _constants(self, params: MachaParams) -> SimpleNamespace:
        p = params
        return SimpleNamespace(
            M5=p.cart_mass_kg,
            h=p.h_m,
            d=p.d_m,
            g=p.gravity_m_s2,
            J=p.beam_inertia_kgm2,
            M3L1=p.beam_mass_kg * p.L1_m,
            fv=(p.cart_fv_ns_per_m, p.beam_fv_nms_per_rad),
            fs=(p.cart_fs_n, p.beam_fs_nm),
            fc=(p.cart_fc_n, p.beam_fc_nm),
            vs=(p.cart_vs_m_s, p.beam_vs_rad_s),
            delta=(p.cart_delta, p.beam_delta),
        )

    def _accelerations(
        self, c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        xc, th, xd, thd = x
        s, co = ops.sin(th), ops.cos(th)
        M5, h, g = c.M5, c.h, c.g
        D00 = M5
        D01 = -M5 * h
        D11 = M5 * (xc * xc + h * h) + c.J
        inv_det = 1.0 / (D00 * D11 - D01 * D01)
        r_x = d[0] + M5 * xc * thd * thd - g * M5 * s - c.fv[0] * xd
        r_t = (
            c.d * u[0] * co
            - 2.0 * M5 * xc * xd * thd
            - g * (M5 * xc * co - M5 * h * s + c.M3L1 * co)
            - c.fv[1] * thd
        )
        m00, m01, m11 = D11 * inv_det, -D01 * inv_det, D00 * inv_det
        return [m00 * r_x + m01 * r_t, m01 * r_x + m11 * r_t], [[m00, m01], [m01, m11]]

    def _kinetic_magnitude(self, c: Any, j: int, speed: Any, ops: _ops.Ops) -> Any:
        e = ops.exp(-((speed / c.vs[j]) ** c.delta[j]))
        return c.fs[j] * e + c.fc[j] * (1.0 - e)

    def _breakaway(self, c: Any, j: int) -> Any:
        return c.fs[j]

    @property
    def default_x0(self) -> FloatArray:
        """Cart at mid-beam, beam level, at rest (the paper's simulation start)."""
        return np.array([self.params.beam_length_m / 2.0, 0.0, 0.0, 0.0])

    def holding_force(self, x: object) -> float:
        """The drive force ``F2`` [N] that holds the beam still at the state ``x`` (at rest).

        :math:`F_2 = g (M_5 x \\cos\\theta - M_5 h \\sin\\theta + M_3 L_1 \\cos\\theta) /
        (d\\cos\\theta)` balances gravity on the beam joint.
        """
        xc, th, _, _ = as_vector(x, 4, "x").tolist()
        c = self._c
        grav = c.g * (c.M5 * xc * math.cos(th) - c.M5 * c.h * math.sin(th) + c.M3L1 * math.cos(th))
        return grav / (c.d * math.cos(th))

    def default_sensors(self) -> SensorSuite:
        """Sensor models (assumptions): two magnetostrictive sensors as in the paper.

        Cart position with 10 µm resolution and 0.1 mm noise; the beam angle from the B
        position over d = 1.44 m; velocities by differentiation (noisier).
        """
        d = self.params.d_m
        return SensorSuite(
            (
                SensorChannel(1e-4, 1e-5, note="magnetostrictive cart position"),
                SensorChannel(1e-4 / d, 1e-5 / d, note="angle from the B position / d"),
                SensorChannel(2e-3, 0.0, note="differentiated position"),
                SensorChannel(2e-3 / d, 0.0, note="differentiated angle"),
            )
        )

    def frictionless(self) -> Macha:
        """The same rig without friction on either joint."""
        zero = {
            f: 0.0
            for f in (
                "cart_fs_n",
                "cart_fc_n",
                "cart_fv_ns_per_m",
                "beam_fs_nm",
                "beam_fc_nm",
                "beam_fv_nms_per_rad",
            )
        }
        return Macha(dataclasses.replace(self.params, **zero))

    def energy(self, x: object) -> float:
        """Mechanical energy :math:`T + V` [J] (potential zero at the pivot, beam level)."""
        xc, th, xd, thd = as_vector(x, 4, "x").tolist()
        c = self._c
        D11 = c.M5 * (xc * xc + c.h * c.h) + c.J
        T = 0.5 * (c.M5 * xd * xd + 2.0 * (-c.M5 * c.h) * xd * thd + D11 * thd * thd)
        V = c.g * c.M5 * (xc * math.sin(th) + c.h * math.cos(th)) + c.g * c.M3L1 * math.sin(th)
        return T + V
