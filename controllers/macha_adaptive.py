r"""The MACHA two-loop adaptive friction compensator (Lucet et al., Section IV, eqs. 22–25).

The cart is moved by tilting the beam, so the law is a cascade (the paper's Fig. 3): an outer
cart loop (Cont_c) turns the cart position error into a height reference y_d of the beam end B,
and an inner beam loop (Cont_b) turns the height error into the drive force F2. Each loop
compensates the Stribeck friction of its own joint with an adapted estimate
:math:`\hat F = S(v)^T\hat P`, :math:`\hat P = (\hat f_s, \hat f_c, \hat f_v)`
(:func:`plants.friction.stribeck_regressor`).

**Cart loop** (eq. 25). With :math:`e_c = x - x_d`, :math:`r_c = \dot e_c + \lambda_c e_c`,
:math:`\ddot x_r = \ddot x_d - \lambda_c\dot e_c`:

.. math::

    \frac{M_5 g}{d}\,y_d = k_{1c} r_c - M_5\ddot x_r - S(\dot x)^T\hat P_c
    + k_{ic}\int r_c + k_{2c}\operatorname{sgn}(r_c),

clipped to the beam's ±0.5 rad (|y_d| ≤ d·sin 0.5). With the beam at y = d·sinθ = y_d the cart
row of the model, :math:`M_5\ddot x = -M_5 g\sin\theta - F_c(\dot x)` (the small hθ̈ and
xθ̇² terms neglected, as in the paper), becomes
:math:`M_5\dot r_c = -k_{1c}r_c + S^T(\hat P_c - P_c) - k_{2c}\operatorname{sgn} r_c`.

**Beam loop** (eq. 22). With y = d·sinθ, ẏ = d·cosθ·θ̇, :math:`e_b = y - y_d`,
:math:`r_b = \dot e_b + \lambda_b e_b`, :math:`\ddot y_r = -\lambda_b\dot e_b`:

.. math::

    \tau_a = \frac{D_{22}}{d\cos\theta}\ddot y_r - k_{1b} r_b + G(x, \theta)
    + S(\dot\theta)^T\hat P_b - k_{ib}\int r_b - k_{2b}\operatorname{sgn}(r_b),
    \qquad F_2 = \frac{\tau_a}{d\cos\theta},

:math:`D_{22} = M_5(x^2 + h^2) + J`, :math:`G = g(M_5(x\cos\theta - h\sin\theta) +
M_3L_1\cos\theta)`. At θ = 0 this is the paper's
:math:`F_2 d = J\ddot y_r/d - k_{1b}r + \hat F_b d + M_3 g L_1 + M_5 g x - k_{ib}\int r - u_{rb}`
with the exact inertia and gravity torque of the model in place of its small-angle terms; we
write the beam friction as a torque (P̂_b in N·m, regressor on θ̇ in rad/s), which is the
paper's force at B times d. The inner loop treats y_d as a set-point (ẏ_d = ÿ_d = 0): y_d holds
the switching term k_2c·sgn(r_c), which has no derivative, and the beam loop is about 30× faster
than the cart loop.

**Regressor velocity** (our choice, ``regressor_velocity``). The paper evaluates S at the
measured velocity. S(0) = 0, so a cart that sticks is neither compensated nor adapted, and in an
exact stick–slip simulation (velocity exactly zero while stuck) it then stays stuck for ever
(the real rig's noisy velocity estimate never sits at zero). ``"reference"`` (the default)
evaluates S at the loop's reference velocity instead (ẋ_r = ẋ_d − λ_c·e_c for the cart,
θ̇_r = −λ_b·e_b/(d·cosθ) for the beam), as in desired-compensation adaptive laws: while an
error remains the compensation keeps pushing toward the target and the estimate keeps
growing until the cart breaks free. ``"measured"`` is the paper's literal law.

**Adaptation** (eq. 24). From :math:`V = \tfrac12 m r^2 + \tfrac12\tilde P^T\Gamma^{-1}\tilde P`,
:math:`\tilde P = \hat P - P`, each loop gives :math:`\dot V = -k_1 r^2 - k_2|r| \le 0` with

.. math:: \dot{\hat P} = -\Gamma\,S(v)\,r,

integrated by forward Euler per sample and projected onto P̂ ≥ 0 (friction coefficients are
non-negative; the projection does not increase V). The paper prints :math:`\Gamma S r`; the sign
depends on its error convention, ours follows from the Lyapunov function above with e = y − y_d.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from controllers._checks import finite_vector, nonnegative_float, positive_float
from controllers.law_errors import InvalidParameter
from controllers.protocol import FloatArray, check_measurement
from controllers.reference import ReferenceSample
from plants.friction import stribeck_regressor
from plants.macha import MachaParams

_log = logging.getLogger(__name__)

ReferenceFunction = Callable[[float], ReferenceSample]


@dataclass(frozen=True)
class AdaptiveLoopGains:
    """Gains of one loop of the adaptive controller.

    Attributes
    ----------
    k1 : float
        Proportional gain on the sliding variable r (cart: [N·s/m]; beam: [N·m·s/m]).
    ki : float
        Integral gain on ∫r (the paper uses 0 in both loops).
    k2 : float
        Switching gain of the robust term k2·sgn(r) (cart [N], beam [N·m]).
    lam : float
        λ [1/s] of r = ė + λe.
    Gamma : tuple of float
        Diagonal of the adaptation gain Γ, one entry per (f_s, f_c, f_v), each >= 0.
    """

    k1: float
    ki: float
    k2: float
    lam: float
    Gamma: tuple[float, float, float] = field(default=(0.1, 0.1, 0.1))

    def __post_init__(self) -> None:
        positive_float(self.k1, "k1")
        nonnegative_float(self.ki, "ki")
        nonnegative_float(self.k2, "k2")
        positive_float(self.lam, "lam")
        finite_vector(self.Gamma, 3, "Gamma", nonnegative=True)


#: Beam loop gains of the paper (Section V): k1b = 480, kib = 0, k2b = 2, λ = 10,
#: Γ_beam = diag(0.1, 0.1, 0.2).
PAPER_BEAM_GAINS = AdaptiveLoopGains(k1=480.0, ki=0.0, k2=2.0, lam=10.0, Gamma=(0.1, 0.1, 0.2))
#: Cart loop gains of the paper: k1c = 2, kic = 0, k2c = 0.1, λ = 0.1, Γ_cart = diag(0.1, 0.1, 0.1).
PAPER_CART_GAINS = AdaptiveLoopGains(k1=2.0, ki=0.0, k2=0.1, lam=0.1, Gamma=(0.1, 0.1, 0.1))


@dataclass(frozen=True)
class AdaptiveEstimates:
    """The friction estimates of a run, one row per controller sample.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    cart : ndarray, shape (N, 3)
        P̂_c = (f̂_s [N], f̂_c [N], f̂_v [N·s/m]) after each sample's update.
    beam : ndarray, shape (N, 3)
        P̂_b = (f̂_s [N·m], f̂_c [N·m], f̂_v [N·m·s/rad]).
    """

    t: FloatArray
    cart: FloatArray
    beam: FloatArray

    @property
    def fs_estimate_final(self) -> float:
        """The last estimate of the cart's stiction coefficient f̂_s [N] (the paper's Fig. 14)."""
        return float(self.cart[-1, 0]) if len(self.t) else math.nan


def _sign(v: float) -> float:
    return float((v > 0) - (v < 0))


class RegressorVelocity(Enum):
    """Which velocity the Stribeck regressor S(v) of each loop is evaluated at."""

    #: The loop's reference velocity (ẋ_r, θ̇_r): compensation stays active while stuck.
    REFERENCE = "reference"
    #: The measured velocity (ẋ, θ̇), as printed in the paper.
    MEASURED = "measured"


class MachaAdaptive:
    """The two-loop adaptive MACHA position controller behind the Controller protocol.

    Parameters
    ----------
    reference : callable
        ``reference(t) -> ReferenceSample`` giving x_d [m], ẋ_d, ẍ_d.
    params : MachaParams, optional
        The model: Table 1 values and the Stribeck shapes (v_s, δ) of the regressors.
    cart_gains, beam_gains : AdaptiveLoopGains, optional
        The paper's gains by default.
    initial_cart_estimate, initial_beam_estimate : array_like, shape (3,), optional
        P̂(0) >= 0 (zeros by default: no friction knowledge).
    sample_time : float
        T_s [s] (10 ms in the paper).
    regressor_velocity : RegressorVelocity or str
        ``"reference"`` (default) or ``"measured"`` (the paper's literal law); module docstring.
    max_history : int or None
        Keep only the newest ``max_history`` samples of the estimate history (≈ 300 B each) —
        set it for long runs on a rig; ``None`` keeps everything (offline analysis).

    Attributes
    ----------
    cart_estimate, beam_estimate : ndarray, shape (3,)
        The current P̂_c, P̂_b.

    Examples
    --------
    >>> from controllers.reference import FilteredStep
    >>> ctl = MachaAdaptive(FilteredStep(1.1, 1.9, 1.5))
    >>> round(float(ctl.step(0.0, [1.1, 0.0, 0.0, 0.0])[0]), 2)   # below the 109.72 N hold
    56.61
    """

    n_outputs = 4
    n_inputs = 1

    def __init__(
        self,
        reference: ReferenceFunction,
        *,
        params: MachaParams | None = None,
        cart_gains: AdaptiveLoopGains = PAPER_CART_GAINS,
        beam_gains: AdaptiveLoopGains = PAPER_BEAM_GAINS,
        initial_cart_estimate: ArrayLike | None = None,
        initial_beam_estimate: ArrayLike | None = None,
        sample_time: float = 0.01,
        regressor_velocity: RegressorVelocity | str = RegressorVelocity.REFERENCE,
        max_history: int | None = None,
    ) -> None:
        if not callable(reference):
            raise InvalidParameter("reference", "a callable t -> ReferenceSample", reference)
        self.reference = reference
        try:
            self.regressor_velocity = RegressorVelocity(regressor_velocity)
        except ValueError:
            raise InvalidParameter(
                "regressor_velocity", "'reference' or 'measured'", regressor_velocity
            ) from None
        self.params = params if params is not None else MachaParams()
        if not isinstance(self.params, MachaParams):
            raise InvalidParameter("params", "a plants.MachaParams", params)
        for name, gains in (("cart_gains", cart_gains), ("beam_gains", beam_gains)):
            if not isinstance(gains, AdaptiveLoopGains):
                raise InvalidParameter(name, "an AdaptiveLoopGains", gains)
        self.cart_gains = cart_gains
        self.beam_gains = beam_gains
        self._cart_gamma = np.asarray(cart_gains.Gamma, dtype=float)
        self._beam_gamma = np.asarray(beam_gains.Gamma, dtype=float)
        zeros = np.zeros(3)
        self.initial_cart_estimate = finite_vector(
            zeros if initial_cart_estimate is None else initial_cart_estimate,
            3,
            "initial_cart_estimate",
            nonnegative=True,
        )
        self.initial_beam_estimate = finite_vector(
            zeros if initial_beam_estimate is None else initial_beam_estimate,
            3,
            "initial_beam_estimate",
            nonnegative=True,
        )
        self.sample_time = positive_float(sample_time, "sample_time")
        if max_history is not None and not (isinstance(max_history, int) and max_history >= 1):
            raise InvalidParameter("max_history", "an integer >= 1 or None", max_history)
        self.max_history = max_history
        self._use_reference = self.regressor_velocity is RegressorVelocity.REFERENCE
        self.reset()

    def reset(self) -> None:
        """Restore the initial estimates, zero the integrals, clear the estimate history."""
        self.cart_estimate = self.initial_cart_estimate.copy()
        self.beam_estimate = self.initial_beam_estimate.copy()
        self._cart_integral = 0.0
        self._beam_integral = 0.0
        self._history_t: deque[float] = deque(maxlen=self.max_history)
        self._history_cart: deque[FloatArray] = deque(maxlen=self.max_history)
        self._history_beam: deque[FloatArray] = deque(maxlen=self.max_history)
        self.last_height_reference_m = math.nan

    @property
    def estimates(self) -> AdaptiveEstimates:
        """The estimate history since the last :meth:`reset`."""
        return AdaptiveEstimates(
            t=np.array(self._history_t),
            cart=np.array(self._history_cart).reshape(-1, 3),
            beam=np.array(self._history_beam).reshape(-1, 3),
        )

    @property
    def fs_estimate_final(self) -> float:
        """The current cart stiction estimate f̂_s [N]."""
        return float(self.cart_estimate[0])

    def _cart_loop(self, t: float, x: float, xd: float) -> tuple[float, float, FloatArray]:
        """Height reference y_d [m], the sliding variable r_c and the regressor S(ẋ)."""
        p, k = self.params, self.cart_gains
        ref = self.reference(t)
        e = x - ref.position
        e_dot = xd - ref.velocity
        r = e_dot + k.lam * e
        x_ddot_r = ref.acceleration - k.lam * e_dot
        v = ref.velocity - k.lam * e if self._use_reference else xd
        S = stribeck_regressor(v, p.cart_vs_m_s, p.cart_delta)
        force_n = (
            k.k1 * r
            - p.cart_mass_kg * x_ddot_r
            - float(S @ self.cart_estimate)
            + k.ki * self._cart_integral
            + k.k2 * _sign(r)
        )
        y_max = p.d_m * math.sin(p.angle_limit_rad)
        y_d = p.d_m * force_n / (p.cart_mass_kg * p.gravity_m_s2)
        return min(max(y_d, -y_max), y_max), r, S

    def _beam_loop(
        self, x: float, th: float, thd: float, y_d: float
    ) -> tuple[float, float, FloatArray]:
        """Beam torque τ_a [N·m], the sliding variable r_b and the regressor S(θ̇)."""
        p, k = self.params, self.beam_gains
        M5, h, g, d = p.cart_mass_kg, p.h_m, p.gravity_m_s2, p.d_m
        sin_th, cos_th = math.sin(th), math.cos(th)
        y, y_dot = d * sin_th, d * cos_th * thd
        e, e_dot = y - y_d, y_dot
        r = e_dot + k.lam * e
        y_ddot_r = -k.lam * e_dot
        D22 = M5 * (x**2 + h**2) + p.beam_inertia_kgm2
        gravity = g * (M5 * (x * cos_th - h * sin_th) + p.beam_mass_kg * p.L1_m * cos_th)
        v = -k.lam * e / (d * cos_th) if self._use_reference else thd
        S = stribeck_regressor(v, p.beam_vs_rad_s, p.beam_delta)
        tau = (
            D22 / (d * cos_th) * y_ddot_r
            - k.k1 * r
            + gravity
            + float(S @ self.beam_estimate)
            - k.ki * self._beam_integral
            - k.k2 * _sign(r)
        )
        return tau, r, S

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Return ``[F2]`` [N] for ``y = (x, θ, ẋ, θ̇)`` and adapt the estimates."""
        x, th, xd, thd = check_measurement(y, self.n_outputs).tolist()
        y_d, r_c, S_c = self._cart_loop(t, x, xd)
        tau, r_b, S_b = self._beam_loop(x, th, thd, y_d)
        limit = self.params.force_limit_n
        F2 = min(max(tau / (self.params.d_m * math.cos(th)), -limit), limit)
        if not math.isfinite(F2):
            raise InvalidParameter("y, reference", "values that give a finite F2", (y, t))
        ts = self.sample_time
        self.cart_estimate = np.maximum(self.cart_estimate - ts * self._cart_gamma * S_c * r_c, 0.0)
        self.beam_estimate = np.maximum(self.beam_estimate - ts * self._beam_gamma * S_b * r_b, 0.0)
        self._cart_integral += ts * r_c
        self._beam_integral += ts * r_b
        self.last_height_reference_m = y_d
        self._history_t.append(t)
        self._history_cart.append(self.cart_estimate.copy())
        self._history_beam.append(self.beam_estimate.copy())
        return np.array([F2])
