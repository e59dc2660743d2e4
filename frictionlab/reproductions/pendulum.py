"""The inverted-pendulum paper reproduced: H∞ control with dry friction as a weighted disturbance.

van der Linden & Lambrechts, "H∞ control of an experimental inverted pendulum with dry
friction", IEEE Control Systems 1993 (``shared/seeds/000``; numbers collected in RIGS.md §1).

The paper's standard plant (its Fig. 4) on our :class:`plants.CartPendulum` (voltage input):

- inputs ``n`` (measurement noise on α, x, ẋ, weight ``W_n``), ``d_o`` (position reference,
  entering as an output disturbance on x through ``W_r(s, θ) = 50θ/(s + θ)``), ``d_i`` (the cart
  force, i.e. friction, through ``W_f``) and the control ``u`` [V];
- outputs ``z_e = W_pe·ỹ = x + W_r d_o`` (position error relative to the reference, selector
  ``W_pe = [0 1 0]``), ``z_u = W_u u`` and the measurements ``y = ỹ + W_n n``.

Three designs, each "the largest θ with ‖T_zw‖∞ ≤ 1" (:func:`lmi_design.largest_weight_parameter`):

1. ``tracking``: ``W_r(s, θ)``, effort and noise weights (and, for Riccati only, a tiny ``W_f``);
2. ``disturbance``: ``W_f = θ``, no reference;
3. ``combined``: ``W_f = 1`` plus the tracking weights.

Each design is judged by the rise time of its reference step, the peak cart excursion under a
unit force step on the cart (linear loop), and the cart limit cycle of a nonlinear simulation
with Coulomb friction and stiction from a small initial angle (controller discretised and run in
:class:`controllers.LTIController`), plus, for the tracking controller, the two classic fixes
(dither and velocity-sign Coulomb compensation, :mod:`controllers.baselines`).

Every value the paper does not give is chosen in :class:`PendulumDesignChoices` (one place).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import control
import numpy as np

from controllers import Controller, LTIController
from controllers.baselines import CoulombCompensation, Dither
from frictionlab.reproductions.comparison import comparison_row as _row
from lmi_design.discretize import discretize_controller
from lmi_design.regions import LMIRegion
from lmi_design.search import (
    NoCertifiedDesign,
    WeightSearchError,
    WeightSearchResult,
    largest_weight_parameter,
)
from lmi_design.standard_plant import (
    ExogenousInput,
    GeneralizedPlant,
    Injection,
    PerformanceOutput,
    build_generalized_plant,
)
from lmi_design.weights import reference_weight
from plants import CartPendulum, Trajectory, simulate

__all__ = [
    "DESIGNS",
    "PAPER",
    "DesignName",
    "PendulumDesignChoices",
    "analysis_plant",
    "design_plant",
    "run",
]

_log = logging.getLogger(__name__)

DesignName = Literal["tracking", "disturbance", "combined"]
DESIGNS: tuple[DesignName, ...] = ("tracking", "disturbance", "combined")
MEASUREMENTS = ("alpha", "x", "x_dot")

#: What the paper reports (RIGS.md §1), the numbers our results are compared with.
PAPER: dict[str, float] = {
    "gamma_tracking": 0.0334,
    "gamma_disturbance": 4.11,
    "gamma_combined": 0.0329,
    "bandwidth_tracking_rad_s": 50 * 0.0334,
    "rise_time_tracking_s": 2.0,
    "rise_time_combined_s": 1.5,
    "force_excursion_ratio": 30.0,
    # "a limit cycle of about 180 mm" / "about 5 mm": the measure is not named; compared
    # with our peak-to-peak cart position (see _limit_cycle_mm).
    "limit_cycle_tracking_mm": 180.0,
    "limit_cycle_combined_mm": 5.0,
    "classic_fix_improvement": 2.0,
}


def _choice(default: Any, why: str, unit: str) -> Any:
    return field(default=default, metadata={"source": why, "unit": unit})


@dataclass(frozen=True)
class PendulumDesignChoices:
    """Every number of the reproduction the paper does not give, with the reasoning.

    The paper's Tables I–III are garbled in the OCR: the control-effort and noise weights and
    the tiny friction weight of the tracking design are not legible. A user with the real rig
    replaces them here.
    """

    reference_dc_gain: float = _choice(
        50.0, "given: W_r(s, θ) = 50/(s/θ + 1), Table I (static error < 1/50)", "1"
    )
    effort_weight_per_v: float = _choice(
        0.2,
        "chosen: the OCR shows '5' for the control-energy weight; read as an allowed effort of "
        "5 V per unit exogenous input (half the ±10 V amplifier range), W_u = 1/5 V⁻¹. With it "
        "the tracking optimum lands near the paper's θ (0.031 vs 0.0334)",
        "1/V",
    )
    noise_weight: float = _choice(
        1e-2,
        "chosen: the OCR shows '10^-?·I'. 1e-2 in SI units (10 mrad, 10 mm, 10 mm/s) is a "
        "few times the paper's '< 1 %' sensor errors (1 % of ±0.26 rad and of ±0.5 m). The "
        "controllers' fastest poles are set by the LMI rebuild, not by W_n alone: ≈ 177, "
        "3900 and 410 rad/s (tracking, disturbance, combined; full run, 2026-12) against the "
        "1571 rad/s Nyquist frequency of the 2 ms loop, so only the disturbance design is "
        "above it (flagged in the comparison: its limit cycle is the sampled controller's); "
        "the sampled loops still keep the designed force excursion (run()'s "
        "'sampled_force_excursion_m')",
        "rad, m, m/s per unit n",
    )
    tiny_force_weight_n: float = _choice(
        1e-3,
        "chosen: the paper keeps 'a small weight' on d_i in the tracking design only so that the "
        "Riccati method has no transmission zero at s = 0; 1 mN changes the LMI level by "
        "only ≈ 0.3 % (checked at θ = 3e-3)",
        "N per unit d_i",
    )
    combined_force_weight_n: float = _choice(
        1.0, "given: W_f = 1 in the combined design (Table III)", "N per unit d_i"
    )
    sample_time_s: float = _choice(
        0.002,
        "chosen: 500 Hz, well above the ≈ 1.6 rad/s bandwidth and the ≈ 5 rad/s unstable pole; "
        "the paper's dSPACE rate is not given",
        "s",
    )
    initial_angle_rad: float = _choice(
        0.05, "chosen: 'a small initial angle' (paper Fig. 7 shows a few degrees)", "rad"
    )
    dither_amplitude_v: float = _choice(
        1.0,
        "chosen: 5 N at the assumed 5 N/V force gain, above the cart's 4 N break-away force, so "
        "the dither alone keeps the cart sliding",
        "V",
    )
    dither_frequency_hz: float = _choice(
        20.0, "chosen: well above the loop bandwidth, below Nyquist of the 500 Hz loop", "Hz"
    )
    coulomb_band_m_s: float = _choice(
        0.005,
        "chosen: linear band of the velocity-sign compensation so tacho noise at rest does not "
        "chatter",
        "m/s",
    )

    def describe(self) -> dict[str, dict[str, Any]]:
        """Value, unit and reason of every choice (JSON-ready)."""
        return {f.name: {"value": getattr(self, f.name), **dict(f.metadata)} for f in fields(self)}


# --------------------------------------------------------------------------------------------
# Standard plants


def design_plant(
    design: DesignName,
    theta: float,
    *,
    rig: CartPendulum | None = None,
    choices: PendulumDesignChoices | None = None,
    for_riccati: bool = False,
) -> GeneralizedPlant:
    """The paper's standard plant ``P(s, θ)`` for one design.

    Parameters
    ----------
    design : {"tracking", "disturbance", "combined"}
        Which of the paper's three designs.
    theta : float
        The weight parameter: the corner [rad/s] of ``W_r`` (tracking, combined) or the force
        weight ``W_f`` [N] (disturbance).
    rig : CartPendulum, optional
        The rig (voltage input); linearised upright at rest.
    choices : PendulumDesignChoices, optional
        The weights the paper does not give.
    for_riccati : bool
        Add the tiny cart-force weight to the tracking plant (the Riccati method needs it).

    Returns
    -------
    GeneralizedPlant
        ``w = (d_o?, d_i?, n_alpha, n_x, n_x_dot)``, ``u = (u,)``, ``z = (z_e, z_u)``,
        ``y = (alpha, x, x_dot)``. θ enters only ``A`` and ``B1``, affinely.
    """
    if design not in DESIGNS:
        raise ValueError(f"design must be one of {DESIGNS}; got {design!r}")
    rig = rig if rig is not None else CartPendulum()
    if rig.input_names != ("u",):
        raise ValueError(f"rig must have the voltage input ('u',); got {rig.input_names}")
    c = choices if choices is not None else PendulumDesignChoices()
    G = rig.linearize(np.zeros(rig.n_states), np.zeros(rig.n_inputs))
    exogenous: list[ExogenousInput] = []
    if design in ("tracking", "combined"):
        Wr = reference_weight(theta, dc_gain=c.reference_dc_gain)
        exogenous.append(ExogenousInput("d_o", "x", Wr, Injection.PLANT_OUTPUT))
    if design == "disturbance":
        exogenous.append(ExogenousInput("d_i", "F_d", theta))
    elif design == "combined":
        exogenous.append(ExogenousInput("d_i", "F_d", c.combined_force_weight_n))
    elif for_riccati:
        exogenous.append(ExogenousInput("d_i", "F_d", c.tiny_force_weight_n))
    exogenous += [
        ExogenousInput(f"n_{m}", m, c.noise_weight, Injection.MEASUREMENT) for m in MEASUREMENTS
    ]
    return build_generalized_plant(
        G,
        controls=["u"],
        measurements=list(MEASUREMENTS),
        exogenous=exogenous,
        performance=[
            PerformanceOutput("z_e", "x", 1.0),
            PerformanceOutput("z_u", "u", c.effort_weight_per_v),
        ],
    )


def analysis_plant(rig: CartPendulum | None = None) -> GeneralizedPlant:
    """Unweighted loop for evaluating a design: inputs ``r`` [m], ``F`` [N]; outputs ``e, alpha, u``.

    The controller sees ``y − (0, r, 0)`` (one degree of freedom, as designed: the reference
    enters as an output disturbance), so ``e = x − r`` [m], ``alpha`` [rad] and ``u`` [V].
    """
    rig = rig if rig is not None else CartPendulum()
    G = rig.linearize(np.zeros(rig.n_states), np.zeros(rig.n_inputs))
    return build_generalized_plant(
        G,
        controls=["u"],
        measurements=list(MEASUREMENTS),
        exogenous=[
            ExogenousInput("r", "x", -1.0, Injection.PLANT_OUTPUT),
            ExogenousInput("F", "F_d", 1.0),
        ],
        performance=[
            PerformanceOutput("e", "x"),
            PerformanceOutput("alpha_out", "alpha"),
            PerformanceOutput("u_out", "u"),
        ],
    )


# --------------------------------------------------------------------------------------------
# Linear evaluation


@dataclass(frozen=True)
class LinearMetrics:
    """Linear closed-loop figures of one design.

    Attributes
    ----------
    rise_time_s : float
        10–90 % rise time of the cart position after a unit reference step [s] (NaN when the
        response does not reach 90 % within the horizon).
    static_error : float
        ``|1 − x(∞)|`` of that step (relative).
    force_excursion_m : float
        Peak ``|x|`` after a unit force step on the cart [m].
    """

    rise_time_s: float
    static_error: float
    force_excursion_m: float


def _rise_time(t: np.ndarray, y: np.ndarray, final: float) -> float:
    if not np.isfinite(final) or final <= 0:
        return math.nan
    above10 = np.nonzero(y >= 0.1 * final)[0]
    above90 = np.nonzero(y >= 0.9 * final)[0]
    if above10.size == 0 or above90.size == 0:
        return math.nan
    return float(t[above90[0]] - t[above10[0]])


def linear_metrics(K: control.StateSpace, rig: CartPendulum, horizon_s: float) -> LinearMetrics:
    """Reference-step rise time and force-step cart excursion of ``K`` on the linearised rig.

    Parameters
    ----------
    K : control.StateSpace
        Continuous controller ``u = K y`` (1 × 3, y = (α, x, ẋ)).
    rig : CartPendulum
        The rig, linearised upright at rest (viscous friction and back-EMF kept).
    horizon_s : float
        Length of the step responses [s] (4001 samples).

    Returns
    -------
    LinearMetrics
        From the loop of :func:`analysis_plant`: ``x`` after a unit reference step ``r``
        (``x = r + e``) and after a unit force step ``F`` [N] on the cart.
    """
    T = analysis_plant(rig).closed_loop(K)
    t = np.linspace(0.0, horizon_s, 4001)
    e_r = control.forced_response(T[0, 0], t, np.ones_like(t)).outputs
    x_r = 1.0 + np.asarray(e_r).reshape(-1)
    final = 1.0 + float(np.real(control.dcgain(T[0, 0])))
    x_f = np.asarray(control.forced_response(T[0, 1], t, np.ones_like(t)).outputs).reshape(-1)
    return LinearMetrics(_rise_time(t, x_r, final), abs(1.0 - final), float(np.max(np.abs(x_f))))


def sampled_force_excursion(K_d: control.StateSpace, rig: CartPendulum, horizon_s: float) -> float:
    """Peak cart excursion [m] after a unit force step [N] with the sampled controller.

    The loop of :func:`analysis_plant` with the rig sampled exactly (zero-order hold at the
    controller's sample time) and the discrete controller ``K_d``: what the 2 ms loop does,
    to compare with :attr:`LinearMetrics.force_excursion_m` of the continuous design. (A
    controller pole above the Nyquist frequency π/T_s is mapped by Tustin onto the negative
    real axis; whether that matters shows here, at the loop's own frequencies.)

    Parameters
    ----------
    K_d : control.StateSpace
        Discrete controller ``u = K_d y`` (1 × 3, y = (α, x, ẋ)), ``dt = T_s > 0`` [s].
    rig : CartPendulum
        The rig, linearised upright at rest.
    horizon_s : float
        Length of the step response [s].

    Returns
    -------
    float
        ``max_k |x[k]|`` over the horizon [m].

    Raises
    ------
    ValueError
        If ``K_d`` is not discrete or ``horizon_s`` is not positive and finite.
    """
    dt = K_d.dt
    if dt in (0, None) or dt is True:
        raise ValueError(f"K_d must be discrete with a numeric sample time; got dt={dt!r}")
    if not (math.isfinite(horizon_s) and horizon_s > 0):
        raise ValueError(f"horizon_s must be a positive finite time [s]; got {horizon_s!r}")
    Pd = control.sample_system(analysis_plant(rig).P, float(dt), method="zoh")
    loop = Pd.lft(K_d, 1, len(MEASUREMENTS))
    n = round(horizon_s / float(dt)) + 1
    t = np.arange(n) * float(dt)
    x = control.forced_response(loop[0, 1], t, np.ones(n)).outputs
    return float(np.max(np.abs(np.asarray(x))))


def fastest_pole_rad_s(sys: control.StateSpace) -> float:
    """Largest pole modulus ``max |λ(A)|`` of a continuous system [rad/s] (0 if static)."""
    A = np.asarray(sys.A, dtype=float)
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


# --------------------------------------------------------------------------------------------
# Nonlinear simulation


#: The one limit-cycle measure of this reproduction (``limit_cycle_mm``, comparison rows).
LIMIT_CYCLE_MEASURE = "max − min of the cart position x over the second half of the run"


def _limit_cycle_mm(traj: Trajectory, settle_fraction: float = 0.5) -> float:
    """Peak-to-peak cart position over the last part of a trajectory [mm].

    Peak to peak (max − min), not the half amplitude: the issue asks for the limit cycle
    "peak to peak", and the paper's "≈ 180 mm" / "≈ 5 mm" do not name their measure.
    """
    t = np.asarray(traj.t)
    x = np.asarray(traj.x)[:, 2]
    tail = t >= t[0] + settle_fraction * (t[-1] - t[0])
    return float(1e3 * (np.max(x[tail]) - np.min(x[tail])))


def _simulate(
    rig: CartPendulum, controller: Controller, t_final: float, alpha0: float
) -> Trajectory:
    """Nonlinear run (Coulomb + stiction on the cart) from rest at the angle ``alpha0`` [rad]."""
    x0 = np.zeros(rig.n_states)
    x0[0] = alpha0
    return simulate(rig, controller, t_final, x0=x0)


def _classic_fixes(
    inner_factory: Callable[[], Controller], rig: CartPendulum, c: PendulumDesignChoices
) -> dict[str, Controller]:
    """The tracking controller with dither, and with velocity-sign Coulomb compensation."""
    k_u = rig.params.force_gain_n_per_v
    return {
        "tracking_dither": Dither(inner_factory(), c.dither_amplitude_v, c.dither_frequency_hz),
        "tracking_coulomb_comp": CoulombCompensation(
            inner_factory(),
            rig.params.coulomb_force_n,
            velocity_index=MEASUREMENTS.index("x_dot"),
            n_outputs=len(MEASUREMENTS),
            band_m_s=c.coulomb_band_m_s,
            input_per_newton=1.0 / k_u,
        ),
    }


# --------------------------------------------------------------------------------------------
# The reproduction


_BRACKETS: dict[str, tuple[float, float]] = {
    "tracking": (5e-3, 0.5),
    "disturbance": (0.1, 1e3),
    "combined": (5e-3, 0.5),
}


def _search(
    design: DesignName,
    rig: CartPendulum,
    c: PendulumDesignChoices,
    *,
    method: Literal["lmi", "riccati"],
    rtol: float,
    want_design: bool = True,
    tiny_force_weight: bool | None = None,
    pole_region: LMIRegion | None = None,
) -> WeightSearchResult:
    if design not in DESIGNS:
        raise ValueError(f"design must be one of {DESIGNS}; got {design!r}")
    if method not in ("lmi", "riccati"):
        raise ValueError(f"method must be 'lmi' or 'riccati'; got {method!r}")
    lo, hi = _BRACKETS[design]
    tiny = method == "riccati" if tiny_force_weight is None else tiny_force_weight
    return largest_weight_parameter(
        lambda th: design_plant(design, th, rig=rig, choices=c, for_riccati=tiny),
        lo,
        hi,
        rtol=rtol,
        method=method,
        design=want_design,
        pole_region=pole_region,
    )


def _riccati_theta(
    design: DesignName,
    rig: CartPendulum,
    c: PendulumDesignChoices,
    rtol: float,
    *,
    tiny_force_weight: bool = True,
) -> tuple[float | None, str]:
    """θ* by the Riccati path, or ``None`` with the reason when Riccati cannot solve."""
    from lmi_design.errors import LmiDesignError

    try:
        res = _search(
            design,
            rig,
            c,
            method="riccati",
            rtol=rtol,
            want_design=False,
            tiny_force_weight=tiny_force_weight,
        )
    except (LmiDesignError, WeightSearchError, ValueError, np.linalg.LinAlgError) as exc:
        _log.info("Riccati cannot solve the %s design: %s", design, exc)
        return None, f"{type(exc).__name__}: {exc}"
    return res.theta, "solved"


def find_design(
    design: DesignName,
    *,
    rig: CartPendulum | None = None,
    choices: PendulumDesignChoices | None = None,
    method: Literal["lmi", "riccati"] = "lmi",
    rtol: float = 1e-3,
    pole_region: LMIRegion | None = None,
) -> WeightSearchResult:
    """Largest θ and its certified controller for one of the paper's designs.

    Parameters
    ----------
    design : {"tracking", "disturbance", "combined"}
        Which of the paper's designs.
    rig : CartPendulum, optional
        The rig (voltage input); default parameters when omitted.
    choices : PendulumDesignChoices, optional
        The weights the paper does not give (defaults documented there).
    method : {"lmi", "riccati"}
        LMI optimum per bisection step (one compiled problem) or a Riccati design per step (the
        tracking plant then carries the tiny force weight the Riccati method needs).
    rtol : float
        Relative precision of θ*.
    pole_region : LMIRegion, optional
        LMI only: closed-loop pole region of the certified controller (e.g.
        ``lmi_design.regions.disk(0, π/(2T_s))``); θ* itself is searched without it. Not the
        reproduction's default: every region tried (disks of 200–3000 rad/s) brings the
        controllers' poles below the 2 ms Nyquist frequency but roughly halves the combined
        design's advantage (force-excursion ratio 30 → 8–12, limit-cycle ratio 9 → 3.5–4.5).

    Returns
    -------
    WeightSearchResult
        With ``controller`` (``u = K y``, y = (α, x, ẋ)) certified at ``theta_design``.

    Raises
    ------
    ValueError
        If ``pole_region`` is given with ``method="riccati"``, or on a bad design or method.
    """
    rig = rig if rig is not None else CartPendulum()
    c = choices if choices is not None else PendulumDesignChoices()
    if pole_region is not None and method != "lmi":
        raise ValueError(
            f"pole_region needs method='lmi' (Riccati cannot take a region); got {method!r}"
        )
    return _search(design, rig, c, method=method, rtol=rtol, pole_region=pole_region)


def run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    """Reproduce the pendulum paper; a JSON-ready result with a ``"comparison"`` table.

    Parameters
    ----------
    quick : bool
        Coarser θ precision (1e-2 instead of 1e-3) and shorter nonlinear simulations (8 s
        instead of 30 s; the limit cycle settles within 3 s, period ≈ 1.2 s).
    artifacts : dict, optional
        Receives the simulated :class:`plants.Trajectory` objects by key
        (``"<controller>_limit_cycle"``).

    Returns
    -------
    dict
        Keys ``gamma_tracking``, ``gamma_disturbance``, ``gamma_combined`` (LMI θ*),
        ``riccati`` (the same three, ``None`` where Riccati cannot solve),
        ``riccati_tracking_without_force_weight`` (θ and the reason, the paper's point),
        ``effort_bound_theta`` (``k_u/W_u``, the disturbance design's analytic bound),
        ``force_excursion_m`` and ``force_excursion_ratio`` (tracking / combined),
        ``sampled_force_excursion_m`` (the same with the 2 ms controller on the exactly
        sampled rig), ``pole_region`` (``None``: the LMI designs are unconstrained),
        ``nyquist_rad_s``, ``controller_fastest_pole_rad_s`` and
        ``closed_loop_fastest_pole_rad_s`` per design,
        ``limit_cycle_mm`` (``tracking``, ``combined``, ``disturbance``, ``tracking_dither``,
        ``tracking_coulomb_comp``; cart position peak to peak over the second half of each
        run [mm]), ``limit_cycle_of_sampled_controller_only`` (those of
        them whose design has a controller pole above ``nyquist_rad_s``: their limit cycle is
        the sampled controller's, not the design's), ``rise_time_s`` per design, ``closed_loop_norm`` per
        design, ``controller_order``, ``choices`` (the assumed values with reasons), timings
        and ``comparison``.
    """
    t_start = time.perf_counter()
    rig = CartPendulum()
    c = PendulumDesignChoices()
    rtol = 1e-2 if quick else 1e-3
    t_sim = 8.0 if quick else 30.0

    searches = {d: find_design(d, rig=rig, choices=c, rtol=rtol) for d in DESIGNS}
    riccati: dict[str, float | None] = {}
    riccati_notes: dict[str, str] = {}
    for d in DESIGNS:
        riccati[d], riccati_notes[d] = _riccati_theta(d, rig, c, rtol)
    # The paper's reason for the tiny force weight: without it Riccati cannot solve tracking.
    bare_theta, bare_note = _riccati_theta("tracking", rig, c, rtol, tiny_force_weight=False)

    metrics: dict[str, LinearMetrics] = {}
    discrete: dict[str, control.StateSpace] = {}
    designed: dict[str, control.StateSpace] = {}
    closed_loop_pole: dict[str, float] = {}
    for d, res in searches.items():
        if res.controller is None or res.theta_design is None or not res.certified:
            raise NoCertifiedDesign(res.theta, res.theta_design, res.closed_loop_norm)
        designed[d] = res.controller
        T_zw = design_plant(d, res.theta_design, rig=rig, choices=c).closed_loop(res.controller)
        closed_loop_pole[d] = fastest_pole_rad_s(T_zw)
        metrics[d] = linear_metrics(res.controller, rig, horizon_s=15.0)
        discrete[d] = discretize_controller(res.controller, c.sample_time_s)
    sampled = {d: sampled_force_excursion(discrete[d], rig, horizon_s=15.0) for d in DESIGNS}

    controllers: dict[str, Controller] = {
        d: LTIController(discrete[d], name=f"hinf_{d}") for d in DESIGNS
    }
    controllers.update(
        _classic_fixes(lambda: LTIController(discrete["tracking"], name="hinf_tracking"), rig, c)
    )
    limit_cycle: dict[str, float] = {}
    for name, ctrl in controllers.items():
        traj = _simulate(rig, ctrl, t_sim, c.initial_angle_rad)
        limit_cycle[name] = _limit_cycle_mm(traj)
        if artifacts is not None:
            artifacts[f"{name}_limit_cycle"] = traj

    excursion = {d: metrics[d].force_excursion_m for d in DESIGNS}
    ratio = excursion["tracking"] / excursion["combined"]
    result: dict[str, Any] = {
        "paper": "van der Linden & Lambrechts 1993, H∞ control of an inverted pendulum with "
        "dry friction",
        "quick": quick,
        "gamma_tracking": searches["tracking"].theta,
        "gamma_disturbance": searches["disturbance"].theta,
        "gamma_combined": searches["combined"].theta,
        "riccati": riccati,
        "riccati_notes": riccati_notes,
        "riccati_tracking_without_force_weight": {"theta": bare_theta, "note": bare_note},
        "bandwidth_tracking_rad_s": c.reference_dc_gain * searches["tracking"].theta,
        "effort_bound_theta": rig.params.force_gain_n_per_v / c.effort_weight_per_v,
        "closed_loop_norm": {d: searches[d].closed_loop_norm for d in DESIGNS},
        "theta_design": {d: searches[d].theta_design for d in DESIGNS},
        "controller_order": {d: int(designed[d].nstates) for d in DESIGNS},
        "rise_time_s": {d: metrics[d].rise_time_s for d in DESIGNS},
        "static_error": {d: metrics[d].static_error for d in DESIGNS},
        "force_excursion_m": excursion,
        "force_excursion_ratio": ratio,
        "sampled_force_excursion_m": sampled,
        "pole_region": None,
        "nyquist_rad_s": math.pi / c.sample_time_s,
        "controller_fastest_pole_rad_s": {d: fastest_pole_rad_s(designed[d]) for d in DESIGNS},
        "closed_loop_fastest_pole_rad_s": closed_loop_pole,
        "limit_cycle_mm": limit_cycle,
        "limit_cycle_of_sampled_controller_only": _sampled_only(
            {d: fastest_pole_rad_s(designed[d]) for d in DESIGNS},
            math.pi / c.sample_time_s,
            limit_cycle,
        ),
        "search_steps": {d: searches[d].iterations for d in DESIGNS},
        "search_solve_time_s": {d: float(sum(searches[d].solve_times_s)) for d in DESIGNS},
        "choices": c.describe(),
        "elapsed_s": time.perf_counter() - t_start,
    }
    result["comparison"] = _comparison(result)
    return result


def _design_of(controller_name: str) -> str:
    """The design a simulated controller is built from (``tracking_dither`` -> ``tracking``)."""
    return next(d for d in DESIGNS if controller_name == d or controller_name.startswith(d + "_"))


def _sampled_only(
    poles_rad_s: dict[str, float], nyquist_rad_s: float, limit_cycle_mm: dict[str, float]
) -> list[str]:
    """The simulated controllers whose design has a controller pole above Nyquist.

    Their 2 ms Tustin controller is not the designed one (the pole lands on the negative real
    z axis), so their limit cycle is that of the sampled controller, not of the design.
    """
    return [n for n in limit_cycle_mm if poles_rad_s[_design_of(n)] > nyquist_rad_s]


def _sampled_caveat(r: dict[str, Any], *names: str) -> str:
    """A note prefix flagging limit cycles of controllers that are not the design sampled.

    A prefix, not a suffix: the text table cuts long notes.
    """
    flagged = [n for n in names if n in r["limit_cycle_of_sampled_controller_only"]]
    if not flagged:
        return ""
    return (
        f"FLAG: {', '.join(flagged)} has a controller pole above the Nyquist frequency, so "
        "its limit cycle is that of the sampled controller, not of the design; "
    )


def _comparison(r: dict[str, Any]) -> list[dict[str, Any]]:
    lc = r["limit_cycle_mm"]
    rows = []
    effort_bound = r["effort_bound_theta"]
    for d in DESIGNS:
        paper, ours = PAPER[f"gamma_{d}"], r[f"gamma_{d}"]
        within = abs(math.log(ours / paper)) < math.log(2.0)
        note = "within a factor 2 of the paper"
        if d == "disturbance":
            note = (
                f"θ* ≈ k_u/W_u = {effort_bound:.3g}: cancelling a static cart force F takes "
                "u = −F/k_u, so θ·W_u·|u/F| ≤ 1 bounds θ by the force gain over the effort "
                "weight; both are unknown for the paper's rig (its 4.11 implies k_u/W_u ≈ 4)"
            )
        elif not within:
            note = "our rig model and the effort/noise weights differ from the paper's"
        rows.append(
            _row(
                f"largest θ, {d} design (LMI)",
                paper,
                ours,
                "rad/s" if d != "disturbance" else "N",
                within,
                note,
            )
        )
    bare = r["riccati_tracking_without_force_weight"]
    rows.append(
        _row(
            "Riccati needs the tiny force weight in the tracking design",
            True,
            bare["theta"] is None and r["riccati"]["tracking"] is not None,
            "bool",
            bare["theta"] is None and r["riccati"]["tracking"] is not None,
            f"without W_f: {bare['note']}; the LMI method solves it without (a singular problem)",
        )
    )
    keep = r["gamma_combined"] / r["gamma_tracking"]
    rows.append(
        _row(
            "θ combined / θ tracking (bandwidth kept)",
            PAPER["gamma_combined"] / PAPER["gamma_tracking"],
            keep,
            "1",
            keep > 0.9,
            "adding W_f = 1 barely costs bandwidth, as in the paper",
        )
    )
    bw = r["bandwidth_tracking_rad_s"]
    rows.append(
        _row(
            "guaranteed bandwidth 50·θ, tracking design",
            PAPER["bandwidth_tracking_rad_s"],
            bw,
            "rad/s",
            1.4 <= bw <= 1.8,
            "paper: at least 50 × 0.0334 ≈ 1.5–1.7 rad/s; the weight W_r fixes it, the effort "
            "and noise weights decide how far it can go",
        )
    )
    rise_c = r["rise_time_s"]["combined"]
    rows.append(
        _row(
            "rise time, combined design",
            PAPER["rise_time_combined_s"],
            rise_c,
            "s",
            bool(np.isfinite(rise_c) and rise_c <= PAPER["rise_time_combined_s"]),
            "paper: the real setup reaches the reference within 1.5 s; ours is the linear "
            "10–90 % rise time",
        )
    )
    rise = r["rise_time_s"]["tracking"]
    rows.append(
        _row(
            "rise time, tracking design",
            PAPER["rise_time_tracking_s"],
            rise,
            "s",
            bool(np.isfinite(rise) and rise <= PAPER["rise_time_tracking_s"]),
            "paper: at most 2 s from the 1.5 rad/s bandwidth",
        )
    )
    ratio = r["force_excursion_ratio"]
    rows.append(
        _row(
            "cart excursion under a unit force step, tracking / combined",
            PAPER["force_excursion_ratio"],
            ratio,
            "1",
            ratio >= 10.0,
            "an order of magnitude or more counts as reproduced",
        )
    )
    sampled, continuous = r["sampled_force_excursion_m"], r["force_excursion_m"]
    drift = max(abs(sampled[d] / continuous[d] - 1.0) for d in DESIGNS)
    poles = r["controller_fastest_pole_rad_s"]
    above = [d for d in DESIGNS if poles[d] > r["nyquist_rad_s"]]
    rows.append(
        _row(
            "sampled (2 ms) vs continuous force excursion, largest relative change",
            None,
            drift,
            "1",
            drift < 1e-2,
            "controller fastest poles "
            + ", ".join(f"{d} {poles[d]:.0f}" for d in DESIGNS)
            + f" rad/s vs Nyquist {r['nyquist_rad_s']:.0f} rad/s"
            + (
                f" ({', '.join(above)} above it; Tustin maps such poles onto the negative real "
                "z axis; this row checks the sampled loop still does what was designed)"
                if above
                else ""
            )
            + "; no pole region (find_design(pole_region=) brings them below Nyquist but "
            "halves the combined design's advantage)",
        )
    )
    nyquist = r["nyquist_rad_s"]
    for d in DESIGNS:
        above_it = poles[d] > nyquist
        rows.append(
            _row(
                f"fastest controller pole, {d} design, vs Nyquist {nyquist:.0f} rad/s",
                None,
                poles[d],
                "rad/s",
                not above_it,
                (
                    f"{poles[d] / nyquist:.2g}x the Nyquist frequency π/T_s of the 2 ms loop: "
                    "the Tustin controller that runs is not the design (the pole lands on the "
                    "negative real z axis), so simulated results of this design are the "
                    "sampled controller's"
                )
                if above_it
                else f"below the Nyquist frequency π/T_s ({poles[d] / nyquist:.2g}x); the 2 ms "
                "controller approximates the design",
            )
        )
    for d in DESIGNS:
        rows.append(
            _row(
                f"limit cycle, {d} controller (simulated)",
                PAPER.get(f"limit_cycle_{d}_mm"),
                lc[d],
                "mm peak to peak",
                None,
                _sampled_caveat(r, d)
                + f"ours: cart position peak to peak ({LIMIT_CYCLE_MEASURE}); "
                + (
                    "the paper's number is read as peak to peak too (the issue's reading); "
                    "the paper only says 'a limit cycle of about' and does not name the "
                    f"measure: as a half peak-to-peak amplitude ours would be {lc[d] / 2:.3g} "
                    "mm; "
                    if d in ("tracking", "combined")
                    else ""
                )
                + "absolute size depends on our assumed friction levels and force gain"
                + ("; paper: measured on the rig" if d == "combined" else ""),
            )
        )
    red = lc["tracking"] / max(lc["combined"], 1e-6)
    rows.append(
        _row(
            "limit cycle reduction, tracking / combined",
            PAPER["limit_cycle_tracking_mm"] / PAPER["limit_cycle_combined_mm"],
            red,
            "1",
            red >= 5.0,
            _sampled_caveat(r, "tracking", "combined")
            + "paper: 180 mm simulated vs 5 mm measured (different sources); ours: both "
            "simulated",
        )
    )
    why = {
        "tracking_dither": "the limit cycle is a slow, large loop oscillation; a 20 Hz dither "
        "moves the 2.6 kg cart by only F/(mω²) ≈ 0.1 mm and does not change its velocity "
        "reversals, so it barely helps in our model",
        "tracking_coulomb_comp": "our simulated friction is exactly Coulomb with the level the "
        "compensation assumes, so velocity-sign compensation cancels it while sliding and "
        "only stiction is left; on the real rig (unknown, varying friction, tacho noise) the "
        "paper found far less",
    }
    for fix in ("tracking_dither", "tracking_coulomb_comp"):
        gain = lc["tracking"] / max(lc[fix], 1e-6)
        rows.append(
            _row(
                f"limit cycle reduction by {fix.removeprefix('tracking_')}",
                PAPER["classic_fix_improvement"],
                gain,
                "1",
                1.2 <= gain <= 5.0 and gain < red / 2,
                _sampled_caveat(r, fix)
                + "paper: about a factor 2, far less than the combined redesign (holds for a "
                f"factor 1.2-5 that is under half the redesign's); ours: {why[fix]}",
            )
        )
    return rows
