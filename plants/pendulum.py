"""The Delft cart with inverted pendulum and dry friction (van der Linden & Lambrechts, 1993).

Every number of the rig, with its source or the reason for our assumption, is in
:class:`CartPendulumParams`.

Model. The pendulum is a uniform rod of mass :math:`m` and length :math:`L` (pivot to tip),
centre of mass at :math:`l_c = L/2`, inertia about the pivot :math:`J_p = m L^2/3`; it is a
*hollow steel tube* whose wall is thin compared with its length, so the tube's radial extent
adds a negligible :math:`m r^2/2` and the slender-rod value holds. The cart (cart, belt, motor
reflected) has equivalent mass :math:`M_c`. With :math:`\\alpha` the angle from upright (positive
when the tip moves towards +x) and :math:`x` the cart position, Lagrange's equations give

.. math::

    \\begin{bmatrix} J_p & m l_c \\cos\\alpha \\\\ m l_c \\cos\\alpha & M_c + m \\end{bmatrix}
    \\begin{bmatrix} \\ddot\\alpha \\\\ \\ddot x \\end{bmatrix} =
    \\begin{bmatrix} m g l_c \\sin\\alpha - b_\\alpha \\dot\\alpha \\\\
    F + F_d + m l_c \\dot\\alpha^2 \\sin\\alpha - b_x \\dot x + f \\end{bmatrix}

where :math:`f` is the cart's dry friction (Coulomb :math:`F_c` when sliding, up to the
break-away force :math:`F_s` when stuck) and :math:`F` the drive force. With
``input_form="voltage"`` (default) :math:`F = k_u u - b_{emf} \\dot x` (voltage-driven amplifier:
the motor's back-EMF acts as viscous damping); with ``input_form="force"`` :math:`F = u`.
The energy :math:`E = \\tfrac12 (M_c+m)\\dot x^2 + m l_c \\cos\\alpha\\,\\dot x\\dot\\alpha
+ \\tfrac12 J_p \\dot\\alpha^2 + m g l_c (1 + \\cos\\alpha)` is conserved without friction
and input.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar, Literal

import numpy as np

from plants import _ops
from plants._validation import FloatArray, as_vector, check_fields
from plants.errors import InvalidParameter
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorSuite

_PAPER = "van der Linden & Lambrechts 1993 (seeds/000)"

#: Tacho time constant [s] for the opt-in lag: the slowest first-order sensor with the paper's
#: "bandwidth > 100 Hz", 1 / (2 pi 100 Hz) (an assumption; the paper gives no number).
TACHO_LAG_S = 1.0 / (2.0 * math.pi * 100.0)


@dataclass(frozen=True)
class CartPendulumParams:
    """Physical parameters of the Delft cart-pendulum rig (SI units)."""

    cart_mass_kg: float = field(
        default=2.0,
        metadata={"source": f"{_PAPER}: equivalent mass of cart + belt + motor", "unit": "kg"},
    )
    rod_mass_kg: float = field(
        default=0.6, metadata={"source": f"{_PAPER}: hollow steel pendulum, 0.6 kg", "unit": "kg"}
    )
    rod_length_m: float = field(
        default=0.57, metadata={"source": f"{_PAPER}: 0.57 m from pivot to tip", "unit": "m"}
    )
    gravity_m_s2: float = field(
        default=9.81,
        metadata={"source": "standard gravity (as in the MACHA paper)", "unit": "m/s^2"},
    )
    force_gain_n_per_v: float = field(
        default=5.0,
        metadata={
            "source": "assumption (not given): stall force 50 N at the amplifier's 10 V, i.e. "
            "tens of newtons as a 400 W motor on a belt drive gives",
            "unit": "N/V",
        },
    )
    back_emf_damping_ns_per_m: float = field(
        default=10.0,
        metadata={
            "source": "assumption (not given): voltage-driven DC motor; no-load cart speed "
            "5 m/s at 10 V gives b = 50 N / 5 m/s",
            "unit": "N*s/m",
        },
    )
    coulomb_force_n: float = field(
        default=3.0,
        metadata={
            "source": "assumption (not given; paper: 'considerable' Coulomb friction): a few "
            "newtons on the 2 kg cart",
            "unit": "N",
        },
    )
    breakaway_force_n: float = field(
        default=4.0,
        metadata={
            "source": "assumption (not given; paper: stiction acts as a dead zone): 4/3 of the "
            "Coulomb level, a typical static/kinetic ratio for roller bearings on steel bars",
            "unit": "N",
        },
    )
    cart_viscous_ns_per_m: float = field(
        default=0.5,
        metadata={"source": "assumption (not given): light bearing/belt damping", "unit": "N*s/m"},
    )
    pivot_viscous_nms_per_rad: float = field(
        default=5e-4,
        metadata={
            "source": "assumption (not given; paper: low-friction roller bearings)",
            "unit": "N*m*s/rad",
        },
    )
    amplifier_limit_v: float = field(
        default=10.0,
        metadata={"source": "assumption: +-10 V amplifier input (RIGS.md)", "unit": "V"},
    )
    track_half_length_m: float = field(
        default=0.5,
        metadata={"source": "assumption (not given): +-0.5 m usable track", "unit": "m"},
    )
    angle_limit_rad: float = field(
        default=math.radians(15.0),
        metadata={"source": f"{_PAPER}: angle limited to +-15 deg from vertical", "unit": "rad"},
    )

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=(
                "cart_mass_kg",
                "rod_mass_kg",
                "rod_length_m",
                "gravity_m_s2",
                "force_gain_n_per_v",
                "amplifier_limit_v",
                "track_half_length_m",
                "angle_limit_rad",
            ),
            nonnegative=(
                "back_emf_damping_ns_per_m",
                "coulomb_force_n",
                "breakaway_force_n",
                "cart_viscous_ns_per_m",
                "pivot_viscous_nms_per_rad",
            ),
        )
        if self.breakaway_force_n < self.coulomb_force_n:
            raise InvalidParameter(
                type(self).__name__,
                "breakaway_force_n",
                self.breakaway_force_n,
                f">= coulomb_force_n = {self.coulomb_force_n}",
            )

    @property
    def rod_inertia_pivot_kgm2(self) -> float:
        """Inertia of the rod about the pivot, :math:`m L^2 / 3` [kg·m²]."""
        return self.rod_mass_kg * self.rod_length_m**2 / 3.0


@dataclass(frozen=True)
class CartPendulumGeometry:
    """Sizes for drawing the rig [m]."""

    track_half_length_m: float
    rod_length_m: float
    rod_radius_m: float = 0.01
    cart_size_m: tuple[float, float, float] = (0.15, 0.10, 0.06)


class CartPendulum(Rig):
    """Inverted pendulum on a cart with dry friction on the cart.

    Parameters
    ----------
    params : CartPendulumParams, optional
        The parameter set (defaults: the paper's numbers plus documented assumptions).
    input_form : {"voltage", "force"}
        ``"voltage"``: input ``u`` [V] to the amplifier (saturates at ±``amplifier_limit_v``);
        ``"force"``: input ``F`` [N] on the cart (saturates at the same physical force).

    Notes
    -----
    States ``(alpha, alpha_dot, x, x_dot)`` [rad, rad/s, m, m/s], ``alpha = 0`` upright;
    outputs ``(alpha, x, x_dot)`` (RVDT, magnetostrictive position, tacho); disturbance
    ``F_d`` [N] on the cart. :meth:`linearize` keeps viscous friction and back-EMF, drops
    Coulomb friction and stiction.

    Examples
    --------
    >>> rig = CartPendulum()
    >>> sys = rig.linearize([0, 0, 0, 0], [0])
    >>> bool(max(sys.poles().real) > 0)   # the upright position is unstable
    True
    """

    name: ClassVar[str] = "pendulum"
    state_names = ("alpha", "alpha_dot", "x", "x_dot")
    state_units = ("rad", "rad/s", "m", "m/s")
    disturbance_names = ("F_d",)
    disturbance_units = ("N",)
    output_names = ("alpha", "x", "x_dot")
    output_units = ("rad", "m", "m/s")
    q_index = (0, 2)
    v_index = (1, 3)
    friction_coordinates = (1,)
    friction_joint_names = ("cart",)
    output_state_index = (0, 2, 3)

    def __init__(
        self,
        params: CartPendulumParams | None = None,
        *,
        input_form: Literal["voltage", "force"] = "voltage",
    ) -> None:
        if input_form not in ("voltage", "force"):
            raise ValueError(f"input_form must be 'voltage' or 'force'; got {input_form!r}")
        self.input_form = input_form
        p = params if params is not None else CartPendulumParams()
        if not isinstance(p, CartPendulumParams):
            raise TypeError(f"params must be CartPendulumParams; got {type(p).__name__}")
        super().__init__(p)
        if input_form == "voltage":
            self.input_names, self.input_units = ("u",), ("V",)
            limit = p.amplifier_limit_v
        else:
            self.input_names, self.input_units = ("F",), ("N",)
            limit = p.amplifier_limit_v * p.force_gain_n_per_v
        self.input_limits = (np.array([-limit]), np.array([limit]))
        self.state_limits = {
            "alpha": (-p.angle_limit_rad, p.angle_limit_rad),
            "x": (-p.track_half_length_m, p.track_half_length_m),
        }
        self.geometry = CartPendulumGeometry(p.track_half_length_m, p.rod_length_m)

    def _constants(self, params: CartPendulumParams) -> SimpleNamespace:
        p = params
        voltage = getattr(self, "input_form", "voltage") == "voltage"
        return SimpleNamespace(
            J=p.rod_inertia_pivot_kgm2,
            Mt=p.cart_mass_kg + p.rod_mass_kg,
            mlc=p.rod_mass_kg * p.rod_length_m / 2.0,
            g=p.gravity_m_s2,
            ku=p.force_gain_n_per_v if voltage else 1.0,
            bx=p.cart_viscous_ns_per_m + (p.back_emf_damping_ns_per_m if voltage else 0.0),
            ba=p.pivot_viscous_nms_per_rad,
            fc=p.coulomb_force_n,
            fs=p.breakaway_force_n,
        )

    def _accelerations(
        self, c: Any, x: Any, u: Any, d: Any, ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        alpha, alpha_dot, _, x_dot = x
        s, co = ops.sin(alpha), ops.cos(alpha)
        mc = c.mlc * co
        inv_det = 1.0 / (c.J * c.Mt - mc * mc)
        r_a = c.mlc * c.g * s - c.ba * alpha_dot
        r_x = c.ku * u[0] + d[0] + c.mlc * s * alpha_dot * alpha_dot - c.bx * x_dot
        m00, m01, m11 = c.Mt * inv_det, -mc * inv_det, c.J * inv_det
        a0 = [m00 * r_a + m01 * r_x, m01 * r_a + m11 * r_x]
        return a0, [[m00, m01], [m01, m11]]

    def _fused_rk4(
        self, c: Any, u: Sequence[float], d: Sequence[float], dirs: list[int], stuck: list[bool]
    ) -> Callable[[list[float], float], list[float]] | None:
        """RK4 of the equations in :meth:`_accelerations`, fused into scalar code.

        The simulator's hot loop: constants are bound once per step, no lists are built inside
        the stages. With the cart stuck its acceleration is exactly zero and the holding force
        :math:`-a_{0,x} / (M^{-1})_{xx}` enters the pendulum's equation; sliding, the Coulomb
        force :math:`-\\operatorname{sgn}(v) F_c` does.
        """
        if c is not self._c:
            return None
        J, Mt, mlc, g, bx, ba = c.J, c.Mt, c.mlc, c.g, c.bx, c.ba
        mlcg = mlc * g
        JMt = J * Mt
        force = c.ku * u[0] + d[0]
        held = bool(stuck[0]) if stuck else False
        friction = -dirs[0] * c.fc if dirs and not held else 0.0
        sin, cos = math.sin, math.cos

        def acc(al: float, ald: float, xd: float) -> tuple[float, float]:
            s = sin(al)
            mc = mlc * cos(al)
            inv = 1.0 / (JMt - mc * mc)
            r_a = mlcg * s - ba * ald
            r_x = force + mlc * s * ald * ald - bx * xd
            m01 = -mc * inv
            if held:
                m11 = J * inv
                a0x = m01 * r_a + m11 * r_x
                return Mt * inv * r_a + m01 * r_x + m01 * (-a0x / m11), 0.0
            r_x += friction
            return Mt * inv * r_a + m01 * r_x, m01 * r_a + J * inv * r_x

        def integrate(x: list[float], h: float) -> list[float]:
            al, ald, xp, xd = x
            hh = 0.5 * h
            a1, b1 = acc(al, ald, xd)
            a2, b2 = acc(al + hh * ald, ald + hh * a1, xd + hh * b1)
            al3, ald3, xd3 = al + hh * (ald + hh * a1), ald + hh * a2, xd + hh * b2
            a3, b3 = acc(al3, ald3, xd3)
            ald2, xd2 = ald + hh * a1, xd + hh * b1
            al4, ald4, xd4 = al + h * ald3, ald + h * a3, xd + h * b3
            a4, b4 = acc(al4, ald4, xd4)
            h6 = h / 6.0
            return [
                al + h6 * (ald + 2.0 * ald2 + 2.0 * ald3 + ald4),
                ald + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
                xp + h6 * (xd + 2.0 * xd2 + 2.0 * xd3 + xd4),
                xd + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            ]

        return integrate

    def _kinetic_magnitude(self, c: Any, j: int, speed: Any, ops: _ops.Ops) -> Any:
        return c.fc + 0.0 * speed

    def _breakaway(self, c: Any, j: int) -> Any:
        return c.fs

    @property
    def default_x0(self) -> FloatArray:
        """Upright at rest at the track centre."""
        return np.zeros(4)

    def default_sensors(self, *, tacho_lag_s: float | None = None) -> SensorSuite:
        """Sensor models (assumptions; the paper: all < 1 % error, bandwidth > 100 Hz).

        RVDT angle through a 12-bit ADC over ±0.3 rad with 1 mrad noise; magnetostrictive
        position with 10 µm resolution and 0.1 mm noise; tacho on the motor with 5 mm/s noise.

        Parameters
        ----------
        tacho_lag_s : float, optional
            Opt-in first-order lag of the tacho [s] (:class:`plants.sensors.SensorLags`).
            :data:`TACHO_LAG_S` (1.59 ms) is the slowest tacho the paper's "bandwidth
            > 100 Hz" allows, :math:`1/(2\\pi\\,100\\,\\mathrm{Hz})`. None (default): no lag.
        """
        tacho = SensorChannel(
            5e-3,
            0.0,
            note="tacho on the motor"
            + ("" if tacho_lag_s is None else f", first-order lag {tacho_lag_s:g} s"),
            lag_time_constant_s=0.0 if tacho_lag_s is None else tacho_lag_s,
        )
        return SensorSuite(
            (
                SensorChannel(1e-3, 0.6 / 4096, note="RVDT + 12-bit ADC over +-0.3 rad"),
                SensorChannel(1e-4, 1e-5, note="magnetostrictive position"),
                tacho,
            )
        )

    def frictionless(self) -> CartPendulum:
        """The same rig without dry or viscous friction.

        The motor's back-EMF damping is electrical, not friction, and stays (it only acts in
        the voltage input form).
        """
        p = dataclasses.replace(
            self.params,
            coulomb_force_n=0.0,
            breakaway_force_n=0.0,
            cart_viscous_ns_per_m=0.0,
            pivot_viscous_nms_per_rad=0.0,
        )
        return CartPendulum(p, input_form=self.input_form)

    def with_params(self, **changes: Any) -> CartPendulum:
        """A copy with some parameters replaced (same ``input_form``)."""
        return CartPendulum(dataclasses.replace(self.params, **changes), input_form=self.input_form)

    def energy(self, x: object) -> float:
        """Mechanical energy :math:`T + V` [J], potential zero with the rod hanging down.

        :math:`V = m g l_c (1 + \\cos\\alpha) \\ge 0`, so the energy is positive and its
        relative drift is meaningful.
        """
        alpha, alpha_dot, _, x_dot = as_vector(x, 4, "x").tolist()
        c = self._c
        return (
            0.5 * c.Mt * x_dot**2
            + c.mlc * math.cos(alpha) * x_dot * alpha_dot
            + 0.5 * c.J * alpha_dot**2
            + c.mlc * c.g * (1.0 + math.cos(alpha))
        )
