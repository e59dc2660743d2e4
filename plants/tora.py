"""TORA: translational oscillator with rotational actuator (Pavlov, Janssen, van de Wouw &
Nijmeijer, Eindhoven), emulated on an H-bridge X-axis.

Every number of the rig, with its source or the reason for our assumption, is in
:class:`ToraParams`.

``variant="ideal"`` is the paper's model: states :math:`(e, \\dot e, \\theta, \\dot\\theta)`,

.. math::

    \\bar M \\ddot e + m l (\\ddot\\theta\\cos\\theta - \\dot\\theta^2\\sin\\theta) + k e = F_d,
    \\qquad J\\ddot\\theta + m l\\,\\ddot e\\cos\\theta = T_u,

with :math:`\\bar M = M + m`, no friction; energy :math:`\\tfrac12\\bar M\\dot e^2 + m l\\cos\\theta
\\,\\dot e\\dot\\theta + \\tfrac12 J\\dot\\theta^2 + \\tfrac12 k e^2` is conserved when
:math:`T_u = F_d = 0`.

``variant="hbridge"`` is the rig as built. The virtual spring and the disturbance come from the
H-bridge cart's low-level loop :math:`F_m = \\hat F_f(\\dot e) - \\hat F_c(e) - k e + F_d`, acting
on a cart that has its real friction :math:`F_f` (viscous + dry, with stiction) and cogging
:math:`F_c(e)`; the friction estimate is 90 % of the identified one and fades to zero below
:math:`|\\dot e| = 0.035` m/s (the paper's setting), the cogging estimate holds only the first
harmonic of the true cogging; the motor force saturates at :math:`\\pm k_F \\cdot 10` V.
The arm is driven through a planetary gear with backlash:
the motor side (inertia :math:`J_m` referred to the output, angle :math:`\\varphi`, gearhead dry
friction) pushes the arm (inertia :math:`J - J_m`) through a dead zone of width
``backlash_rad`` with a stiff, damped contact. States
:math:`(e, \\dot e, \\theta, \\dot\\theta, \\varphi, \\dot\\varphi)` (``phi``, ``phi_dot`` the
motor side, referred to the output). Outputs the arm states
:math:`(e, \\dot e, \\theta, \\dot\\theta)` as in the ideal variant, or, with
``arm_encoder="motor"``, what the rig's encoder really sees: it sits on the motor, before the
gear's backlash, so the measured angle is the motor-side angle referred to the output,
:math:`(e, \\dot e, \\varphi, \\dot\\varphi)` (output names ``phi``, ``phi_dot``, same order
and units, so a controller designed on :math:`\\theta` runs on it as on the rig).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar, Literal

import numpy as np

from plants import _ops
from plants._validation import FloatArray, as_vector, check_fields, check_positive
from plants.errors import InvalidParameter
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorSuite

_PAPER = "Pavlov et al., TORA paper (seeds/002)"
_ASSUMED = "assumption (paper shows the identified curve only): "


@dataclass(frozen=True)
class ToraParams:
    """Physical parameters of the TORA on the H-bridge (SI units)."""

    M_bar_kg: float = field(
        default=20.965, metadata={"source": f"{_PAPER}: CAD estimate of M + m", "unit": "kg"}
    )
    ml_kgm: float = field(
        default=1.2514, metadata={"source": f"{_PAPER}: CAD estimate of m*l", "unit": "kg*m"}
    )
    J_kgm2: float = field(
        default=0.5405,
        metadata={
            "source": f"{_PAPER}: CAD estimate, arm + gear + motor about the shaft",
            "unit": "kg*m^2",
        },
    )
    k_n_per_m: float = field(
        default=500.0, metadata={"source": f"{_PAPER}: virtual spring", "unit": "N/m"}
    )
    torque_limit_nm: float = field(
        default=109.0,
        metadata={
            "source": f"{_PAPER}: T = g_r*k_T*k_A*u_T = 113*0.0603*1.6 N*m/V; assumption: +-10 V",
            "unit": "N*m",
        },
    )
    cart_force_gain_n_per_v: float = field(
        default=74.4, metadata={"source": f"{_PAPER}: linear motor k_F", "unit": "N/V"}
    )
    arm_length_m: float = field(
        default=0.2,
        metadata={
            "source": "assumption for drawing only (the dynamics use m*l alone): centre of mass "
            "0.2 m from the shaft, i.e. m = 6.3 kg",
            "unit": "m",
        },
    )
    travel_half_length_m: float = field(
        default=0.25,
        metadata={
            "source": "assumption: usable stroke of the H-bridge X-axis, +-0.25 m",
            "unit": "m",
        },
    )
    cart_amplifier_limit_v: float = field(
        default=10.0,
        metadata={
            "source": "assumption: +-10 V command of the linear motor's amplifier",
            "unit": "V",
        },
    )
    cart_coulomb_n: float = field(
        default=6.0,
        metadata={"source": _ASSUMED + "roller bearings of a 21 kg H-bridge axis", "unit": "N"},
    )
    cart_breakaway_n: float = field(
        default=8.0, metadata={"source": _ASSUMED + "4/3 of the Coulomb level", "unit": "N"}
    )
    cart_viscous_ns_per_m: float = field(
        default=15.0, metadata={"source": _ASSUMED + "slope of the friction curve", "unit": "N*s/m"}
    )
    cart_compensation_ratio: float = field(
        default=0.9,
        metadata={"source": f"{_PAPER}: cart friction compensated at 90 %", "unit": "1"},
    )
    cart_compensation_fade_m_s: float = field(
        default=0.035,
        metadata={"source": f"{_PAPER}: compensation scaled down below 0.035 m/s", "unit": "m/s"},
    )
    cogging_amplitude_n: float = field(
        default=3.0, metadata={"source": _ASSUMED + "first harmonic of the cogging", "unit": "N"}
    )
    cogging_second_harmonic_n: float = field(
        default=0.3,
        metadata={
            "source": _ASSUMED + "the part the identified model misses; its stiffness "
            "0.3*4*pi/0.05 = 75 N/m stays well below the 500 N/m spring",
            "unit": "N",
        },
    )
    cogging_period_m: float = field(
        default=0.05,
        metadata={"source": _ASSUMED + "magnet pitch of the linear motor", "unit": "m"},
    )
    arm_viscous_nms_per_rad: float = field(
        default=0.05, metadata={"source": _ASSUMED + "arm bearings", "unit": "N*m*s/rad"}
    )
    gear_coulomb_nm: float = field(
        default=0.8,
        metadata={"source": _ASSUMED + "gearhead friction, 'the main contributor'", "unit": "N*m"},
    )
    gear_breakaway_nm: float = field(
        default=1.0, metadata={"source": _ASSUMED + "5/4 of the Coulomb level", "unit": "N*m"}
    )
    gear_viscous_nms_per_rad: float = field(
        default=0.3, metadata={"source": _ASSUMED + "gearhead viscous slope", "unit": "N*m*s/rad"}
    )
    gear_ratio: float = field(
        default=113.0, metadata={"source": f"{_PAPER}: GP42C ratio (OCR 'i13')", "unit": "1"}
    )
    motor_inertia_kgm2: float = field(
        default=1.34e-5,
        metadata={"source": "Maxon RE40 data sheet rotor inertia 134 g*cm^2", "unit": "kg*m^2"},
    )
    backlash_rad: float = field(
        default=math.radians(0.5),
        metadata={"source": f"{_PAPER}: backlash about 0.5 deg at the output shaft", "unit": "rad"},
    )
    gear_stiffness_nm_per_rad: float = field(
        default=2.0e4,
        metadata={
            "source": "assumption: torsional stiffness of a GP42C-sized gearhead in contact",
            "unit": "N*m/rad",
        },
    )
    gear_contact_damping_nms_per_rad: float = field(
        default=10.0,
        metadata={"source": "assumption: contact damping ratio about 0.1", "unit": "N*m*s/rad"},
    )

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=(
                "M_bar_kg",
                "J_kgm2",
                "k_n_per_m",
                "torque_limit_nm",
                "cart_force_gain_n_per_v",
                "cart_amplifier_limit_v",
                "arm_length_m",
                "travel_half_length_m",
                "cart_compensation_fade_m_s",
                "cogging_period_m",
                "gear_ratio",
                "motor_inertia_kgm2",
                "gear_stiffness_nm_per_rad",
            ),
            nonnegative=(
                "ml_kgm",
                "cart_coulomb_n",
                "cart_breakaway_n",
                "cart_viscous_ns_per_m",
                "cart_compensation_ratio",
                "cogging_amplitude_n",
                "cogging_second_harmonic_n",
                "arm_viscous_nms_per_rad",
                "gear_coulomb_nm",
                "gear_breakaway_nm",
                "gear_viscous_nms_per_rad",
                "backlash_rad",
                "gear_contact_damping_nms_per_rad",
            ),
        )
        owner = type(self).__name__
        if self.ml_kgm**2 >= self.M_bar_kg * self.J_kgm2:
            raise InvalidParameter(
                owner,
                "ml_kgm",
                self.ml_kgm,
                f"< sqrt(M_bar_kg*J_kgm2) = "
                f"{math.sqrt(self.M_bar_kg * self.J_kgm2):.6g} (positive definite mass matrix)",
            )
        if self.motor_inertia_output_kgm2 >= self.J_kgm2:
            raise InvalidParameter(
                owner,
                "motor_inertia_kgm2",
                self.motor_inertia_kgm2,
                "small enough that motor_inertia_kgm2*gear_ratio**2 < J_kgm2",
            )
        for fs, fc in (
            ("cart_breakaway_n", "cart_coulomb_n"),
            ("gear_breakaway_nm", "gear_coulomb_nm"),
        ):
            if getattr(self, fs) < getattr(self, fc):
                raise InvalidParameter(
                    owner, fs, getattr(self, fs), f">= {fc} = {getattr(self, fc)}"
                )

    @property
    def motor_inertia_output_kgm2(self) -> float:
        """Motor rotor inertia referred to the gear output, :math:`J_{rotor} g_r^2` [kg·m²]."""
        return self.motor_inertia_kgm2 * self.gear_ratio**2

    @property
    def delta(self) -> float:
        """:math:`\\Delta = \\bar M J - (m l)^2` [kg²·m²], the mass-matrix determinant at θ = 0."""
        return self.M_bar_kg * self.J_kgm2 - self.ml_kgm**2


@dataclass(frozen=True)
class ToraGeometry:
    """Sizes for drawing the TORA [m]."""

    arm_length_m: float
    travel_half_length_m: float
    cart_size_m: tuple[float, float, float] = (0.40, 0.30, 0.10)


class Tora(Rig):
    """Translational oscillator with rotational actuator.

    Parameters
    ----------
    params : ToraParams, optional
        Parameter set.
    variant : {"ideal", "hbridge"}
        The paper's frictionless model, or the H-bridge rig with friction, cogging and backlash.
    arm_encoder : {"arm", "motor"}
        Which angle the outputs measure: ``"arm"`` (default) the arm angle :math:`\\theta`;
        ``"motor"`` (``variant="hbridge"`` only) the motor-side angle :math:`\\varphi` before
        the backlash, as the rig's Maxon motor encoder does.

    Notes
    -----
    Input ``T_u`` [N·m] (arm torque), disturbance ``F_d`` [N] on the cart, outputs
    ``(e, e_dot, theta, theta_dot)``. For ``"hbridge"`` :meth:`linearize` keeps the dry friction
    and the Coulomb part of its compensation (with its fade) at a joint that slides at the
    operating point, and drops both at a joint at rest (``e_dot == 0`` for the cart,
    ``phi_dot == 0`` for the gear: not differentiable there); it keeps the viscous terms and
    the viscous part of the compensation, the residual cogging, and linearises the gear
    contact law where the teeth touch, or treats the gear as engaged through the centre of the
    gap when the operating point is inside it. The cart amplifier's saturation
    (``cart_force_gain_n_per_v * cart_amplifier_limit_v``) is left out. Away from the gap, the
    saturation and rest, the result is the Jacobian of :meth:`dynamics`.

    Examples
    --------
    >>> import numpy as np
    >>> rig = Tora()
    >>> sys = rig.linearize(np.zeros(4), [0.0])
    >>> K = np.array([[29.0, -1.5, -11.0, -1.9]])
    >>> np.round(np.sort_complex(np.linalg.eigvals(sys.A + sys.B[:, :1] @ K)), 4)[:2]
    array([-1.0313-5.8493j, -1.0313+5.8493j])
    """

    name: ClassVar[str] = "tora"
    input_names = ("T_u",)
    input_units = ("N*m",)
    disturbance_names = ("F_d",)
    disturbance_units = ("N",)
    output_names = ("e", "e_dot", "theta", "theta_dot")
    output_units = ("m", "m/s", "rad", "rad/s")
    output_state_index = (0, 1, 2, 3)

    def __init__(
        self,
        params: ToraParams | None = None,
        *,
        variant: Literal["ideal", "hbridge"] = "ideal",
        arm_encoder: Literal["arm", "motor"] = "arm",
    ) -> None:
        if variant not in ("ideal", "hbridge"):
            raise ValueError(f"variant must be 'ideal' or 'hbridge'; got {variant!r}")
        if arm_encoder not in ("arm", "motor"):
            raise ValueError(f"arm_encoder must be 'arm' or 'motor'; got {arm_encoder!r}")
        if arm_encoder == "motor" and variant != "hbridge":
            raise ValueError(
                "arm_encoder='motor' needs variant='hbridge' (the ideal model has no gear, "
                f"so no motor-side angle); got variant={variant!r}"
            )
        self.arm_encoder = arm_encoder
        if arm_encoder == "motor":
            self.output_names = ("e", "e_dot", "phi", "phi_dot")
            self.output_state_index = (0, 1, 4, 5)
        p = params if params is not None else ToraParams()
        if not isinstance(p, ToraParams):
            raise TypeError(f"params must be ToraParams; got {type(p).__name__}")
        self.variant = variant
        if variant == "ideal":
            self.state_names = ("e", "e_dot", "theta", "theta_dot")
            self.state_units = ("m", "m/s", "rad", "rad/s")
            self.q_index, self.v_index = (0, 2), (1, 3)
            self.friction_coordinates, self.friction_joint_names = (), ()
        else:
            self.state_names = ("e", "e_dot", "theta", "theta_dot", "phi", "phi_dot")
            self.state_units = ("m", "m/s", "rad", "rad/s", "rad", "rad/s")
            self.q_index, self.v_index = (0, 2, 4), (1, 3, 5)
            self.friction_coordinates, self.friction_joint_names = (0, 2), ("cart", "gear")
        super().__init__(p)
        self.input_limits = (np.array([-p.torque_limit_nm]), np.array([p.torque_limit_nm]))
        self.state_limits = {"e": (-p.travel_half_length_m, p.travel_half_length_m)}
        self.geometry = ToraGeometry(p.arm_length_m, p.travel_half_length_m)

    def _constants(self, params: ToraParams) -> SimpleNamespace:
        p = params
        Jm = p.motor_inertia_output_kgm2
        return SimpleNamespace(
            M=p.M_bar_kg,
            ml=p.ml_kgm,
            J=p.J_kgm2,
            Ja=p.J_kgm2 - Jm,
            Jm=Jm,
            k=p.k_n_per_m,
            be=p.cart_viscous_ns_per_m,
            comp=p.cart_compensation_ratio,
            fade=p.cart_compensation_fade_m_s,
            fc_cart=p.cart_coulomb_n,
            fs_cart=p.cart_breakaway_n,
            cog1=p.cogging_amplitude_n,
            cog2=p.cogging_second_harmonic_n,
            wave=2.0 * math.pi / p.cogging_period_m,
            b_arm=p.arm_viscous_nms_per_rad,
            b_gear=p.gear_viscous_nms_per_rad,
            fc_gear=p.gear_coulomb_nm,
            fs_gear=p.gear_breakaway_nm,
            fmax=p.cart_force_gain_n_per_v * p.cart_amplifier_limit_v,
            gap=p.backlash_rad / 2.0,
            kg=p.gear_stiffness_nm_per_rad,
            cg=p.gear_contact_damping_nms_per_rad,
        )

    # ------------------------------------------------------------ equations
    def _accelerations(
        self, c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        if self.variant == "ideal":
            return self._ideal(c, x, u, d, ops)
        return self._hbridge(c, x, u, d, ops, smooth=False)

    def _smooth_accelerations(
        self, c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        if self.variant == "ideal":
            return self._ideal(c, x, u, d, ops)
        return self._hbridge(c, x, u, d, ops, smooth=True)

    @staticmethod
    def _ideal(c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops) -> tuple[list[Any], list[list[Any]]]:
        e, _, th, thd = x
        s, co = ops.sin(th), ops.cos(th)
        mc = c.ml * co
        inv_det = 1.0 / (c.M * c.J - mc * mc)
        r_e = d[0] - c.k * e + c.ml * s * thd * thd
        r_t = u[0]
        m00, m01, m11 = c.J * inv_det, -mc * inv_det, c.M * inv_det
        return [m00 * r_e + m01 * r_t, m01 * r_e + m11 * r_t], [[m00, m01], [m01, m11]]

    @staticmethod
    def _hbridge(
        c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops, *, smooth: bool
    ) -> tuple[list[Any], list[list[Any]]]:
        e, ed, th, thd, phi, phid = x
        s, co = ops.sin(th), ops.cos(th)
        where = ops.where
        # Cart: low-level loop (spring, disturbance, friction and cogging compensation) plus the
        # real viscous friction and cogging. Dry friction enters through the stick-slip solver.
        cog_true = c.cog1 * ops.sin(c.wave * e) + c.cog2 * ops.sin(2.0 * c.wave * e)
        cog_comp = c.cog1 * ops.sin(c.wave * e)
        # |e_dot| through its analytic branch, so the complex-step derivative stays exact.
        speed = where(ops.real(ed) >= 0, ed, -ed)
        fade = where(ops.real(speed) < c.fade, speed / c.fade, 1.0)
        # The Coulomb part of the estimate, sgn(e_dot) decided on the real part: constant (and
        # so exact under the complex step) while sliding, zero at rest, in both models.
        r_ed = ops.real(ed)
        sgn = where(r_ed > 0, 1.0, where(r_ed < 0, -1.0, 0.0))
        dry_estimate = c.fc_cart * sgn
        comp = c.comp * (dry_estimate + c.be * ed) * fade
        motor = d[0] - c.k * e + comp - cog_comp
        if not smooth:  # the linear motor's amplifier saturates at k_F * 10 V
            r_m = ops.real(motor)
            motor = where(r_m > c.fmax, c.fmax, where(r_m < -c.fmax, -c.fmax, motor))
        r_e = motor + cog_true - c.be * ed + c.ml * s * thd * thd
        # Gear contact torque through the backlash dead zone (engaged and linear when smooth).
        rel, rel_dot = phi - th, phid - thd
        if smooth:
            # In contact: the contact law itself; inside the gap: engaged through its centre.
            r = ops.real(rel)
            offset = where(r > c.gap, c.gap, where(r < -c.gap, -c.gap, 0.0))
            tau = c.kg * (rel - offset) + c.cg * rel_dot
        else:
            push = c.kg * (rel - c.gap) + c.cg * rel_dot
            pull = c.kg * (rel + c.gap) + c.cg * rel_dot
            tau = where(
                rel > c.gap,
                where(push > 0, push, 0.0),
                where(rel < -c.gap, where(pull < 0, pull, 0.0), 0.0),
            )
        r_t = tau - c.b_arm * thd
        r_p = u[0] - tau - c.b_gear * phid
        mc = c.ml * co
        inv_det = 1.0 / (c.M * c.Ja - mc * mc)
        m00, m01, m11 = c.Ja * inv_det, -mc * inv_det, c.M * inv_det
        m22 = 1.0 / c.Jm
        zero = 0.0 * m22
        a0 = [m00 * r_e + m01 * r_t, m01 * r_e + m11 * r_t, m22 * r_p]
        return a0, [[m00, m01, zero], [m01, m11, zero], [zero, zero, m22]]

    def _kinetic_magnitude(self, c: Any, j: int, speed: Any, ops: _ops.Ops) -> Any:
        return (c.fc_cart if j == 0 else c.fc_gear) + 0.0 * speed

    def _breakaway(self, c: Any, j: int) -> Any:
        return c.fs_cart if j == 0 else c.fs_gear

    # ------------------------------------------------------------- helpers
    @property
    def default_x0(self) -> FloatArray:
        """At rest at the spring's neutral position."""
        return np.zeros(self.n_states)

    def default_sensors(self) -> SensorSuite:
        """Sensor models (assumptions): incremental encoders.

        A 1 µm linear scale on the cart; the Maxon motor encoder (500 counts, ×4 quadrature,
        through the 113:1 gear) on the arm; velocities from encoder differences.
        """
        arm_count = 2.0 * math.pi / (500 * 4 * self.params.gear_ratio)
        return SensorSuite(
            (
                SensorChannel(0.0, 1e-6, note="linear encoder 1 um"),
                SensorChannel(1e-3, 0.0, note="encoder difference"),
                SensorChannel(0.0, arm_count, note="motor encoder 500 cpt x4 x113"),
                SensorChannel(5e-3, 0.0, note="encoder difference"),
            )
        )

    def frictionless(self) -> Tora:
        """The same rig without dry or viscous friction (cogging and backlash kept)."""
        zero = {
            f: 0.0
            for f in (
                "cart_coulomb_n",
                "cart_breakaway_n",
                "cart_viscous_ns_per_m",
                "arm_viscous_nms_per_rad",
                "gear_coulomb_nm",
                "gear_breakaway_nm",
                "gear_viscous_nms_per_rad",
            )
        }
        return Tora(
            dataclasses.replace(self.params, **zero),
            variant=self.variant,
            arm_encoder=self.arm_encoder,
        )

    def with_params(self, **changes: Any) -> Tora:
        """A copy with some parameters replaced (same ``variant``)."""
        return Tora(
            dataclasses.replace(self.params, **changes),
            variant=self.variant,
            arm_encoder=self.arm_encoder,
        )

    def energy(self, x: object) -> float:
        """Mechanical energy [J] of the ideal model (spring included)."""
        if self.variant != "ideal":
            raise ValueError("energy() is defined for variant='ideal' only")
        e, ed, th, thd = as_vector(x, 4, "x").tolist()
        c = self._c
        return (
            0.5 * c.M * ed * ed
            + c.ml * math.cos(th) * ed * thd
            + 0.5 * c.J * thd * thd
            + 0.5 * c.k * e * e
        )

    @staticmethod
    def exosystem_disturbance(
        amplitude_n: float = 15.0, omega_rad_s: float = 2.0 * math.pi
    ) -> Callable[[float, FloatArray], FloatArray]:
        """The paper's disturbance :math:`F_d = w_1(t) = A\\sin(\\omega t)`.

        It solves :math:`\\dot w_1 = \\omega w_2`, :math:`\\dot w_2 = -\\omega w_1` from
        :math:`w(0) = (0, A)`; the paper uses A = 15 N and 25 N at ω = 2π rad/s.

        Returns
        -------
        callable
            ``d(t, x) -> ndarray (1,)`` for :func:`plants.simulate`.
        """
        check_positive("exosystem_disturbance", "omega_rad_s", omega_rad_s)
        check_positive("exosystem_disturbance", "amplitude_n", amplitude_n, allow_zero=True)

        def disturbance(t: float, x: FloatArray) -> FloatArray:
            return np.array([amplitude_n * math.sin(omega_rad_s * t)])

        return disturbance
