r"""The MACHA sliding-mode controller (Lucet, Liu, Mechbal & Vergé, Section III, eqs. 10–22).

Model (paper eqs. 1–5, 10–11) with viscous friction only, q = (x, θ):

.. math::

    F_p &= -M_5 x\dot\theta^2 + M_5 g\sin\theta + f_{v,c}\dot x, \\
    F_a &= 2M_5 x\dot x\dot\theta + M_5 g(x\cos\theta - h\sin\theta) + M_3 g L_1\cos\theta
           + f_{v,b}\dot\theta, \\
    M_5\ddot x - M_5 h\ddot\theta + F_p &= 0, \qquad
    -M_5 h\ddot x + (M_5(x^2 + h^2) + J)\ddot\theta + F_a = \tau_a = d F_2\cos\theta.

Eliminating ẍ gives the beam row :math:`(M_5x^2 + J)\ddot\theta = \tau_a - F_a - hF_p` and the
cart row :math:`\ddot x = D_\tau\tau_a + H_p` with :math:`D_\tau = h/(M_5x^2 + J)` (eqs. 12–16).

The law (eqs. 17–22): tracking error ε = x_d − x, sliding variable s = ε̇ + λε,
nominal term W = ẍ_d + K_d·ε̇ + K_p·ε, robust term ΔW = ρ·s/(|s| + α), and

.. math::

    \tau_a = \frac{W_{pr} - H_2}{D_\tau}, \qquad
    H_2 = \frac{-hM_5F_a + (M_5(x^2 + h^2) + J)F_p}{(M_5x^2 + J)M_5}.

**How W + ΔW becomes the beam angle and F2** (our derivation; the OCR of eqs. 17–20 is garbled).
Substituting the printed τ_a into the beam row gives

.. math::

    \ddot\theta = \frac{W_{pr}}{h} - \frac{F_p}{M_5 h}\,\kappa, \qquad
    \kappa = 1 + \frac{2M_5h^2}{M_5x^2 + J}\ (\approx 1.002),

i.e. the printed law makes the beam a pendulum of length h pulled toward the angle
:math:`\sin\theta_r = W_{pr}/(g\kappa)`: a beam-angle loop with stiffness
:math:`\omega_b^2 = g/h` (9.9 rad/s) and no damping (F_a even cancels the viscous f_v,b θ̇).
H2's sign on F_p (opposite to H_p) is what makes this beam loop stable: the exact inversion
ẍ = W_pr (H2 = H_p) would leave the unstable zero dynamics θ̈ ≈ +g·sinθ/h of this
non-minimum-phase rig. Once the beam has settled, the cart row gives ẍ ≈ −g·sinθ, so the cart
accelerates at W + ΔW only if the beam tilts *against* it, :math:`W_{pr} = -(W + ΔW)`; with the
printed sign the loop is unstable on the paper's own model.

We therefore implement the law as the cascade it is, with the beam loop made explicit:

1. desired cart acceleration :math:`a_r = W + ΔW` (eqs. 21–22);
2. beam angle command from the cart row at a settled beam (θ̇ = θ̈ = 0, so F_p = −M_5 a_r):
   :math:`\sin\theta_r = (-M_5 a_r - f_{v,c}\dot x)/(M_5 g)`, clipped to the beam's ±0.5 rad
   (compensating the centrifugal M_5xθ̇² here as well closes a positive feedback through θ̇
   that destabilised the loop in simulation);
3. F2 from the beam row, computed torque on θ:
   :math:`\tau_a = F_a + hF_p + (M_5x^2 + J)\,[\omega_b^2(\theta_r - \theta)
   + 2\zeta\omega_b(\dot\theta_r - \dot\theta)]`, :math:`F_2 = \tau_a/(d\cos\theta)`, clipped
   to ±350 N; θ̇_r is a filtered backward difference of θ_r.

The printed law is this cascade with ω_b = √(g/h) (9.9 rad/s) and ζ = 0, and it diverges in
simulation even without friction: with the paper's weak cart gains (K_p = 5, K_d = 0.1; the
boundary layer adds ρ/α·s, so small-signal K_p' = 15.4 s⁻², K_d' = 1.14 s⁻¹) the cart loop
crosses over at about 4 rad/s with only 16° of phase margin, and the undamped beam mode, which
the 10 ms hold drives with a little negative damping, grows until F2 saturates. We keep the
printed stiffness ω_b = √(g/h) and add only the damping ζ = 0.3 (``beam_damping_ratio``), on
θ̇_r − θ̇ so that the beam loop's phase lag at 4 rad/s stays below 3°. On the frictionless
model the 0.8 m step then peaks at 0.18 rad of beam angle and 240 N of drive force (the paper:
0.17 rad, 200 N); a stiffer beam loop (``beam_bandwidth_rad_s``) lowers the beam peak and raises
the force peak.

Variable ρ (Section VI, eq. 26): :math:`\rho = \rho_{max} - (a_1|\dot q|^2 + a_2\dot\varepsilon^2
+ a_3\varepsilon^2)`, clipped to [ρ_min, ρ_max] (the paper: "ρ is always positive"); ρ is
largest, 0.78, at the reference and decreases away from it. See :class:`VariableRho` for our
a1..a3.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers._checks import nonnegative_float, positive_float
from controllers.law_errors import InvalidParameter
from controllers.protocol import FloatArray, check_measurement
from controllers.reference import ReferenceSample
from plants.macha import MachaParams

_log = logging.getLogger(__name__)

ReferenceFunction = Callable[[float], ReferenceSample]


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of the sliding-mode law; defaults are the paper's (Section V).

    Attributes
    ----------
    Kp : float
        K_p [1/s²] = 5.
    Kd : float
        K_d [1/s] = 0.1.
    lam : float
        λ [1/s] = 10, slope of the sliding surface s = ε̇ + λε.
    rho : float
        ρ [m/s²] = 0.52, bound of the robust term ΔW (the fixed-ρ law).
    alpha : float
        α [m/s] = 0.5, boundary layer of ΔW = ρ·s/(|s| + α).
    """

    Kp: float = 5.0
    Kd: float = 0.1
    lam: float = 10.0
    rho: float = 0.52
    alpha: float = 0.5

    def __post_init__(self) -> None:
        for name in ("Kp", "Kd", "lam", "rho", "alpha"):
            positive_float(getattr(self, name), f"gains.{name}")


@dataclass(frozen=True)
class VariableRho:
    r"""The paper's variable ρ (eq. 26) with our choice of a1..a3.

    .. math::

        \rho = \mathrm{clip}\big(\rho_{max} - (a_1(\dot x^2 + \dot\theta^2)
               + a_2\dot\varepsilon^2 + a_3\varepsilon^2),\ \rho_{min},\ \rho_{max}\big)

    The paper gives only ρ_max = 0.78 and the shape. We choose a1..a3 so that ρ falls from
    ρ_max to the fixed law's 0.52 (a drop of 0.26 m/s²) at a typical transient value of each
    term: |ε| = 0.1 m (a3 = 26 1/(m·s²)), |ε̇| = 0.1 m/s (a2 = 26 1/m), |q̇| = 0.2 (a1 = 6.5,
    in the units that make a1·|q̇|² an acceleration). ρ_min = 0.26 m/s², half the fixed value,
    keeps the robust term active during large motions. Near the target ρ → 0.78, which shrinks
    the stiction dead band (see :meth:`MachaSlidingMode.dead_band_m`).

    Attributes
    ----------
    rho_max, rho_min : float
        Bounds [m/s²].
    a1, a2, a3 : float
        Weights of |q̇|², ε̇² and ε², each >= 0.
    """

    rho_max: float = 0.78
    rho_min: float = 0.26
    a1: float = 6.5
    a2: float = 26.0
    a3: float = 26.0

    def __post_init__(self) -> None:
        positive_float(self.rho_max, "rho_max")
        positive_float(self.rho_min, "rho_min")
        if self.rho_min > self.rho_max:
            raise InvalidParameter("rho_min", f"<= rho_max = {self.rho_max}", self.rho_min)
        for name in ("a1", "a2", "a3"):
            nonnegative_float(getattr(self, name), name)

    def __call__(self, q_dot_sq: float, eps_dot: float, eps: float) -> float:
        """ρ [m/s²] for |q̇|², ε̇ [m/s] and ε [m]."""
        drop = self.a1 * q_dot_sq + self.a2 * eps_dot**2 + self.a3 * eps**2
        return min(max(self.rho_max - drop, self.rho_min), self.rho_max)


@dataclass(frozen=True)
class SlidingModeTerms:
    """The law's intermediate quantities at one sample (for logs, tests and plots).

    Attributes
    ----------
    eps, eps_dot : float
        ε [m], ε̇ [m/s].
    s : float
        Sliding variable [m/s].
    rho : float
        ρ used [m/s²].
    W, dW : float
        Nominal and robust terms [m/s²].
    theta_r : float
        Beam angle command [rad].
    tau_a : float
        Beam torque before the force limit [N·m].
    F2 : float
        Drive force after the limit [N].
    """

    eps: float
    eps_dot: float
    s: float
    rho: float
    W: float
    dW: float
    theta_r: float
    tau_a: float
    F2: float


class MachaSlidingMode:
    """The MACHA sliding-mode position controller behind the Controller protocol.

    Parameters
    ----------
    reference : callable
        ``reference(t) -> ReferenceSample`` giving x_d [m], ẋ_d, ẍ_d (e.g.
        :class:`controllers.reference.FilteredStep`).
    params : MachaParams, optional
        The model the law uses (Table 1; the viscous coefficients as the f_v estimates).
    gains : SlidingModeGains, optional
        The paper's gains by default.
    variable_rho : VariableRho, optional
        If given, ρ follows eq. 26 instead of the constant ``gains.rho``.
    sample_time : float
        T_s [s] (10 ms in the paper).
    beam_bandwidth_rad_s : float, optional
        ω_b [rad/s] > 0 of the beam-angle loop; default √(g/h), the printed law's.
    beam_damping_ratio : float
        ζ >= 0 of the beam-angle loop (0 in the printed law, which then diverges; 0.3 default).
    rate_filter_time_s : float
        Time constant [s] >= 0 of the filtered backward difference that gives θ̇_r.

    Examples
    --------
    >>> from controllers.reference import FilteredStep
    >>> smc = MachaSlidingMode(FilteredStep(1.1, 1.9, 1.5))
    >>> F2 = smc.step(0.0, [1.1, 0.0, 0.0, 0.0])[0]   # ε = 0, ε̇ = ẋ_d(0⁺) = 0.533 m/s
    >>> round(float(F2), 1)   # holding force 109.7 N plus the start of the tilt
    117.4
    """

    n_outputs = 4
    n_inputs = 1

    def __init__(
        self,
        reference: ReferenceFunction,
        *,
        params: MachaParams | None = None,
        gains: SlidingModeGains | None = None,
        variable_rho: VariableRho | None = None,
        sample_time: float = 0.01,
        beam_bandwidth_rad_s: float | None = None,
        beam_damping_ratio: float = 0.3,
        rate_filter_time_s: float = 0.02,
    ) -> None:
        if not callable(reference):
            raise InvalidParameter("reference", "a callable t -> ReferenceSample", reference)
        self.reference = reference
        self.params = params if params is not None else MachaParams()
        if not isinstance(self.params, MachaParams):
            raise InvalidParameter("params", "a plants.MachaParams", params)
        self.gains = gains if gains is not None else SlidingModeGains()
        if not isinstance(self.gains, SlidingModeGains):
            raise InvalidParameter("gains", "a SlidingModeGains", gains)
        if variable_rho is not None and not isinstance(variable_rho, VariableRho):
            raise InvalidParameter("variable_rho", "a VariableRho or None", variable_rho)
        self.variable_rho = variable_rho
        self.sample_time = positive_float(sample_time, "sample_time")
        if beam_bandwidth_rad_s is None:
            if not self.params.h_m > 0:
                raise InvalidParameter(
                    "beam_bandwidth_rad_s", "given when params.h_m = 0 (no √(g/h))", None
                )
            beam_bandwidth_rad_s = math.sqrt(self.params.gravity_m_s2 / self.params.h_m)
        self.beam_bandwidth_rad_s = positive_float(beam_bandwidth_rad_s, "beam_bandwidth_rad_s")
        self.beam_damping_ratio = nonnegative_float(beam_damping_ratio, "beam_damping_ratio")
        self.rate_filter_time_s = nonnegative_float(rate_filter_time_s, "rate_filter_time_s")
        self.reset()

    def reset(self) -> None:
        """Forget the beam-angle command history and the last terms."""
        self._theta_r_prev: float | None = None
        self._theta_r_rate = 0.0
        self.last_terms: SlidingModeTerms | None = None

    def rho(self, x_dot: float, theta_dot: float, eps_dot: float, eps: float) -> float:
        """ρ [m/s²]: the constant gain, or eq. 26 when ``variable_rho`` is set."""
        if self.variable_rho is None:
            return self.gains.rho
        return self.variable_rho(x_dot**2 + theta_dot**2, eps_dot, eps)

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Return ``[F2]`` [N] for ``y = (x, θ, ẋ, θ̇)`` at time ``t`` [s]."""
        x, th, xd, thd = check_measurement(y, self.n_outputs).tolist()
        ref = self.reference(t)
        p, k = self.params, self.gains
        M5, h, g, J = p.cart_mass_kg, p.h_m, p.gravity_m_s2, p.beam_inertia_kgm2
        eps = ref.position - x
        eps_dot = ref.velocity - xd
        s = eps_dot + k.lam * eps
        W = ref.acceleration + k.Kd * eps_dot + k.Kp * eps
        rho = self.rho(xd, thd, eps_dot, eps)
        dW = rho * s / (abs(s) + k.alpha)
        a_r = W + dW
        # Beam angle at which the settled beam (θ̇ = θ̈ = 0) gives the cart the acceleration a_r.
        sin_r = (-M5 * a_r - p.cart_fv_ns_per_m * xd) / (M5 * g)
        sin_max = math.sin(p.angle_limit_rad)
        theta_r = math.asin(min(max(sin_r, -sin_max), sin_max))
        if self._theta_r_prev is not None:
            tf, ts = self.rate_filter_time_s, self.sample_time
            raw = (theta_r - self._theta_r_prev) / ts
            self._theta_r_rate = (tf * self._theta_r_rate + ts * raw) / (tf + ts)
        self._theta_r_prev = theta_r
        sin_th, cos_th = math.sin(th), math.cos(th)
        Fp = -M5 * x * thd**2 + M5 * g * sin_th + p.cart_fv_ns_per_m * xd
        Fa = (
            2.0 * M5 * x * xd * thd
            + M5 * g * (x * cos_th - h * sin_th)
            + p.beam_mass_kg * g * p.L1_m * cos_th
            + p.beam_fv_nms_per_rad * thd
        )
        wb, zeta = self.beam_bandwidth_rad_s, self.beam_damping_ratio
        theta_ddot_cmd = wb**2 * (theta_r - th) + 2.0 * zeta * wb * (self._theta_r_rate - thd)
        tau_a = Fa + h * Fp + (M5 * x**2 + J) * theta_ddot_cmd
        limit = p.force_limit_n
        F2 = min(max(tau_a / (p.d_m * cos_th), -limit), limit)
        self.last_terms = SlidingModeTerms(eps, eps_dot, s, rho, W, dW, theta_r, tau_a, F2)
        if not math.isfinite(F2):
            raise InvalidParameter("y, reference", "values that give a finite F2", (y, ref))
        return np.array([F2])

    def dead_band_m(
        self, breakaway_force_n: float, *, beam_breakaway_nm: float = 0.0, x_m: float = 0.0
    ) -> float:
        r"""Largest tracking error at which a settled cart can stay stuck [m].

        At rest with the reference settled (ε̇ = 0, ẍ_d = 0) and the beam at θ_r, the gravity
        force on the cart along the beam is
        :math:`M_5 g\sin\theta_r = -M_5(K_p\varepsilon + \rho\lambda\varepsilon/
        (\lambda|\varepsilon| + \alpha))`. The cart stays stuck while its magnitude is below
        the break-away force; the function returns the |ε| where they are equal (bisection).
        A beam that sticks too can rest off θ_r by up to
        :math:`\Delta\theta = \tau_s/((M_5x^2 + J)\omega_b^2)` (its break-away torque over
        the beam loop's stiffness), which widens the band by the force
        :math:`M_5 g\sin\Delta\theta`.

        Parameters
        ----------
        breakaway_force_n : float
            Static friction limit of the cart f_s [N].
        beam_breakaway_nm : float
            Static friction limit of the beam joint τ_s [N·m] (0: the beam never sticks off θ_r).
        x_m : float
            Cart position [m] for the beam inertia M5·x² + J (0 gives the widest band).

        Returns
        -------
        float
            The dead band [m] (``inf`` if even |ε| = 1 m does not break the cart free).
        """
        fs = nonnegative_float(breakaway_force_n, "breakaway_force_n")
        tau_s = nonnegative_float(beam_breakaway_nm, "beam_breakaway_nm")
        k, p = self.gains, self.params
        M5 = p.cart_mass_kg
        inertia = M5 * x_m**2 + p.beam_inertia_kgm2
        beam_offset_rad = min(tau_s / (inertia * self.beam_bandwidth_rad_s**2), math.pi / 2)
        limit = fs + M5 * p.gravity_m_s2 * math.sin(beam_offset_rad)

        def force(eps: float) -> float:
            rho = self.rho(0.0, 0.0, 0.0, eps)
            return M5 * (k.Kp * eps + rho * k.lam * eps / (k.lam * eps + k.alpha))

        lo, hi = 0.0, 1.0
        if force(hi) <= limit:
            return math.inf
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if force(mid) <= limit else (lo, mid)
        return 0.5 * (lo + hi)
