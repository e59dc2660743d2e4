"""The largest weight parameter for which ‖T_zw‖∞ ≤ 1 is achievable.

The pendulum paper (van der Linden & Lambrechts, 1993) poses its designs not as "minimise γ" but
as "find the largest θ in a weight ``W(s, θ)`` for which a controller with ``‖lft(P(θ), K)‖∞ ≤
1`` exists". With ``γ*(θ)`` the optimal closed-loop level of the plant ``P(θ)`` — non-decreasing
in θ when a larger θ means a larger demand — the answer is ``θ* = sup{θ : γ*(θ) ≤ 1}``, found
by bisection (geometric, since θ ranges over decades).

Three ways to evaluate ``γ*(θ)`` (:class:`SearchPath`):

- ``PARAMETRIC``: when ``P(θ)`` is affine in θ in ``A, B1, C1, D11`` and constant in ``B2, C2,
  D12, D21`` (checked numerically at three points) the projected H∞ LMIs of
  :func:`lmi_design.hinf_lmi.build_hinf_feasibility` are built **once** with ``A = A₀ + θ·A₁``
  etc. as cvxpy ``Parameter`` expressions; each bisection step only sets ``θ.value`` and
  re-solves (DPP). The paper's ``W_r = 50θ/(s + θ)`` realised as ``A_w = −θ, B_w = 50θ,
  C_w = 1`` (:func:`lmi_design.weights.reference_weight`) is of this form.
- ``REBUILD``: any ``P(θ)``; the LMIs are rebuilt and compiled at every step.
- ``RICCATI``: every step designs a Glover–Doyle controller (:func:`lmi_design.hinfsyn` with
  ``method="riccati"``) and takes its recomputed closed-loop norm as the level.

A step's verdict ``γ*(θ) ≤ 1`` is taken from the level its LMI solution *proves*
(:func:`lmi_design.level_check.proven_level`: the solution's ``X, Y`` re-checked in double
precision), not from the solver's ``γ``: near the optimum the solves of these (often singular)
problems end ``OPTIMAL_INACCURATE`` (the pendulum's combined design: 13 of its 15 steps), and
an inaccurate level is not a bound — it can sit on either side of the optimum.  A step whose
solver level is ≤ 1 but whose solution proves no level ≤ 1 counts as infeasible (θ* can only
come out lower, never unproven).  No step designs a controller; only the final design does.

The design returned is made at ``θ_d = θ*·(1 − backoff)`` and certified by recomputing the
closed loop: stable and ``‖lft(P(θ_d), K)‖∞ ≤ 1``; the back-off is doubled while the
certificate fails, and quadrupled when the synthesis itself failed (no controller: on the
singular tracking plant the rebuild's conic solve fails with a numerical error when the slack
of level 1 over ``γ*(θ_d)`` is below ~5e-3, whatever the back-off ladder inside the synthesis).
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import control
import cvxpy as cp
import numpy as np

from lmi_design.assumptions import riccati_violations
from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    InfeasibleLMI,
    LmiDesignError,
    NotStabilizable,
    SolverFailed,
)
from lmi_design.hinf_lmi import HinfFeasibilityProblem, build_hinf_feasibility
from lmi_design.level_check import proven_level
from lmi_design.norms import hinfnorm
from lmi_design.partition import PlantPartition, partition
from lmi_design.regions import LMIRegion
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import solve
from lmi_design.standard_plant import GeneralizedPlant

__all__ = [
    "NoCertifiedDesign",
    "NoFeasibleParameter",
    "ParameterNotAffine",
    "SearchPath",
    "SearchStatus",
    "SearchStep",
    "WeightSearchError",
    "WeightSearchResult",
    "closed_loop_norm",
    "largest_weight_parameter",
]

_log = logging.getLogger(__name__)

PlantBuilder = Callable[[float], GeneralizedPlant]
"""``θ ↦ P(θ)``: the generalized plant for a weight parameter θ."""

#: Relative tolerance of the numerical affinity test of ``P(θ)``.
_AFFINE_RTOL = 1e-9


class WeightSearchError(LmiDesignError):
    """Base class of the errors of :func:`largest_weight_parameter`."""


class NoFeasibleParameter(WeightSearchError):
    """Even the lower end of the bracket is infeasible (``γ*(lo) > 1``).

    Attributes
    ----------
    theta : float
        The lower end tried.
    level : float
        ``γ*`` found there (``inf`` when the step failed).
    """

    def __init__(self, theta: float, level: float) -> None:
        self.theta = theta
        self.level = level
        super().__init__(
            f"‖T‖∞ ≤ 1 is not achievable even at the lower bound θ = {theta:.6g} "
            f"(optimal level {level:.6g}); lower `lo`"
        )


class NoCertifiedDesign(WeightSearchError):
    """The search found θ* but no controller below it passed the closed-loop certificate.

    Attributes
    ----------
    theta : float
        θ* of the search.
    theta_design : float or None
        The last θ a design was tried at.
    closed_loop_norm : float or None
        Its recomputed ``‖lft(P, K)‖∞`` (``inf`` when unstable or the synthesis failed).
    """

    def __init__(
        self, theta: float, theta_design: float | None, closed_loop_norm: float | None
    ) -> None:
        self.theta = theta
        self.theta_design = theta_design
        self.closed_loop_norm = closed_loop_norm
        super().__init__(
            f"no certified controller below θ* = {theta:.6g}: the last design (θ = "
            f"{theta_design}) has closed-loop norm {closed_loop_norm}"
        )


class ParameterNotAffine(WeightSearchError):
    """``parametric=True`` was asked for but ``P(θ)`` is not affine in the LMI parameters.

    Attributes
    ----------
    block : str
        The first offending block (``"A"``, ``"B2"``, ...).
    reason : str
        What was found.
    """

    def __init__(self, block: str, reason: str) -> None:
        self.block = block
        self.reason = reason
        super().__init__(f"P(θ) is not usable by the parametric path: {block} {reason}")


class SearchStatus(enum.Enum):
    """How the bisection ended."""

    #: The bracket ``[θ*, θ_infeasible]`` is narrower than ``rtol``.
    CONVERGED = "converged"
    #: ``hi`` itself is feasible: θ* ≥ hi (``theta`` is ``hi``).
    UPPER_BOUND_FEASIBLE = "upper_bound_feasible"


class SearchPath(enum.Enum):
    """How each bisection step evaluated ``γ*(θ)``."""

    PARAMETRIC = "parametric"
    REBUILD = "rebuild"
    RICCATI = "riccati"


@dataclass(frozen=True)
class SearchStep:
    """One evaluation of the level at a trial θ.

    Attributes
    ----------
    theta : float
        The parameter tried.
    level : float
        ``γ*(θ)`` (LMI optimum, or the Riccati design's recomputed closed-loop norm); ``inf``
        when the solve failed.
    feasible : bool
        ``level ≤ 1``.
    solve_time_s : float
        Wall time of the step [s] (build + solve + proof; the parametric path compiles only
        once).
    status : str
        The solver's mapped status (or ``"riccati"``/error name).
    proven : float
        The level the step's LMI solution proves (:func:`_proof`; ``≤ 1`` exactly when
        ``feasible``); ``inf`` when it proves none, or when the solver's level is above 1 (then
        no proof can be ≤ 1 and none is computed).  For Riccati steps the recomputed
        closed-loop norm, itself a certificate (equal to ``level``).
    """

    theta: float
    level: float
    feasible: bool
    solve_time_s: float
    status: str
    proven: float = math.inf


@dataclass(frozen=True)
class WeightSearchResult:
    """Result of :func:`largest_weight_parameter`.

    Attributes
    ----------
    status : SearchStatus
        How the bisection ended.
    path : SearchPath
        How the steps were evaluated.
    theta : float
        θ*: the largest parameter found feasible.
    theta_infeasible : float or None
        The smallest parameter found infeasible (``None`` when ``hi`` was feasible).
    theta_design : float or None
        θ at which the returned controller was designed (≤ θ*); ``None`` when no design was
        asked for.
    plant : GeneralizedPlant or None
        ``P(theta_design)``.
    controller : control.StateSpace or None
        ``K`` with ``u = K y`` for ``plant``.
    closed_loop_norm : float or None
        Recomputed ``‖lft(P(θ_d), K)‖∞`` (≤ 1 when ``certified``).
    certified : bool
        Closed loop stable and ``closed_loop_norm ≤ 1``.
    steps : tuple of SearchStep
        Every evaluation, in order.
    setup_time_s : float
        Time spent before the first step [s] (affinity check and building the parametric
        problem; 0 for the other paths).
    """

    status: SearchStatus
    path: SearchPath
    theta: float
    theta_infeasible: float | None
    theta_design: float | None
    plant: GeneralizedPlant | None
    controller: control.StateSpace | None
    closed_loop_norm: float | None
    certified: bool
    steps: tuple[SearchStep, ...]
    setup_time_s: float = 0.0

    @property
    def iterations(self) -> int:
        """Number of level evaluations."""
        return len(self.steps)

    @property
    def solve_times_s(self) -> tuple[float, ...]:
        """Per-step wall times [s]."""
        return tuple(s.solve_time_s for s in self.steps)


# --------------------------------------------------------------------------------------------
# Scaling and the affine decomposition


_PARAM_BLOCKS = ("A", "B1", "C1", "D11")
_FIXED_BLOCKS = ("B2", "C2", "D12", "D21")


def _balanced(b: PlantPartition, t: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The blocks of ``P`` in balanced state coordinates (``t`` from :func:`balancing_scaling`).

    A diagonal state similarity leaves ‖lft(P, K)‖∞ unchanged; the LMI variables then have
    comparable entries, so the solver's absolute tolerances mean the same for every state.
    """
    s = scale_states(b, balancing_scaling(b) if t is None else t)
    return {name: getattr(s, name) for name in (*_PARAM_BLOCKS, *_FIXED_BLOCKS)}


def _partition_of(blocks: dict[str, np.ndarray], dt: float) -> PlantPartition:
    """A :class:`PlantPartition` of numeric ``blocks`` (``D22 = 0``: it enters no H∞ LMI)."""
    p2, m2 = blocks["C2"].shape[0], blocks["B2"].shape[1]
    return PlantPartition(
        A=blocks["A"], B1=blocks["B1"], B2=blocks["B2"], C1=blocks["C1"], C2=blocks["C2"],
        D11=blocks["D11"], D12=blocks["D12"], D21=blocks["D21"], D22=np.zeros((p2, m2)), dt=dt,
    )  # fmt: skip


def _proof(b: PlantPartition, lmi: HinfFeasibilityProblem, level: float) -> float:
    """The level the solution ``X, Y`` of ``lmi`` proves on ``b`` (``inf``: none).

    :func:`lmi_design.level_check.proven_level` from the solver's level; when that finds no
    proof (it widens the level by 1 % at most) but the solver's level is below 1, level 1
    itself is checked — all a bisection step has to decide.
    """
    if not level <= 1.0:
        return math.inf  # not computed: a proof is ≥ the solver's level, so it cannot be ≤ 1
    X, Y = lmi.X.value, lmi.Y.value
    if X is None or Y is None or not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        return math.inf
    proven = proven_level(b, level, X, Y)
    if not np.isfinite(proven) and level < 1.0:
        proven = proven_level(b, 1.0, X, Y)
    return float(proven)


def _resolved_proof(build: PlantBuilder, theta: float, solver: str) -> float:
    """A level ``P(θ)`` provably reaches, by stronger means than the step's one-shot solve.

    For the few steps (those next to θ*) whose one-shot solve reports a level ≤ 1 that its
    ``X, Y`` do not prove: the parametric problem is compiled once with the scaling of the
    bracket's mean, and its solutions there can violate the LMIs by ~1e-3 of the level
    (pendulum disturbance design at θ = 24.8045: solver 0.99994, proven 1.00032; the Riccati
    optimum is 0.99953).  First the synthesis' own optimal-level solve (re-centred on a first
    solution: :func:`lmi_design.lmi_synthesis.optimal_level`) and the level its ``X, Y``
    prove; when that proves no level ≤ 1 on a
    regular plant (Riccati's assumptions hold), the recomputed closed-loop norm of the
    Glover–Doyle optimal controller, itself a certificate (a plant of ``test_search``: LMI
    proofs 1.0019 at a θ where the Riccati controller reaches 0.99773).  ``inf``: no proof.
    """
    from lmi_design import hinfsyn  # type: ignore[attr-defined]
    from lmi_design.lmi_synthesis import optimal_level

    gp = build(theta)
    b = partition(gp.P, gp.nmeas, gp.ncon)
    regular = not tuple(riccati_violations(b))
    try:
        proven = optimal_level(b, solver).proven
    except LmiDesignError as exc:
        _log.info("θ = %.6g: optimal-level re-solve failed: %s", theta, exc)
        proven = math.inf
    if proven <= 1.0 or not regular:
        return proven
    try:
        K = hinfsyn(gp.P, gp.nmeas, gp.ncon, method="riccati").K
    except LmiDesignError as exc:
        _log.info("θ = %.6g: Riccati design failed: %s", theta, exc)
        return proven
    norm = closed_loop_norm(gp, K)
    _log.info("θ = %.6g: LMI proof %.6g, Riccati controller certifies %.6g", theta, proven, norm)
    return min(proven, norm)


@dataclass(frozen=True)
class _AffinePlant:
    """``M(θ) = M₀ + θ·M₁`` for the blocks in ``_PARAM_BLOCKS``, constants for the rest."""

    offset: dict[str, np.ndarray]
    slope: dict[str, np.ndarray]
    fixed: dict[str, np.ndarray]
    #: Sample time [s] of the plant family (0: continuous; else the discrete LMIs are used).
    dt: float = 0.0

    @property
    def discrete(self) -> bool:
        """Discrete-time plant family."""
        return self.dt != 0

    def at(self, theta: float) -> PlantPartition:
        """The balanced blocks at ``θ`` as a partition (numeric, for the proof)."""
        blocks = {n: self.offset[n] + theta * self.slope[n] for n in _PARAM_BLOCKS}
        return _partition_of({**blocks, **self.fixed}, self.dt)


def _affine_decomposition(build: PlantBuilder, lo: float, hi: float) -> _AffinePlant:
    """Fit ``P(θ)`` as affine from ``lo`` and ``hi``, verify at the geometric mean, or raise."""
    mid = math.sqrt(lo * hi)
    parts = []
    for th in (lo, hi, mid):
        gp = build(th)
        parts.append(partition(gp.P, gp.nmeas, gp.ncon))
    # One scaling for every θ (that of the mean), so that the scaled blocks stay affine.
    t = balancing_scaling(parts[2])
    s_lo, s_hi, s_mid = (_balanced(p, t) for p in parts)
    for name in s_lo:
        if not (s_lo[name].shape == s_hi[name].shape == s_mid[name].shape):
            raise ParameterNotAffine(name, "changes shape with θ")
    fixed = {}
    for name in _FIXED_BLOCKS:
        scale = max(1.0, float(np.max(np.abs(s_lo[name]), initial=0.0)))
        if not (
            np.allclose(s_lo[name], s_hi[name], rtol=0, atol=_AFFINE_RTOL * scale)
            and np.allclose(s_lo[name], s_mid[name], rtol=0, atol=_AFFINE_RTOL * scale)
        ):
            raise ParameterNotAffine(name, "depends on θ (it must be constant)")
        fixed[name] = s_lo[name]
    offset, slope = {}, {}
    for name in _PARAM_BLOCKS:
        m1 = (s_hi[name] - s_lo[name]) / (hi - lo)
        m0 = s_lo[name] - lo * m1
        predicted = m0 + mid * m1
        scale = max(1.0, float(np.max(np.abs(s_hi[name]), initial=0.0)))
        if not np.allclose(predicted, s_mid[name], rtol=0, atol=_AFFINE_RTOL * scale):
            raise ParameterNotAffine(name, "is not affine in θ")
        offset[name], slope[name] = m0, m1
    return _AffinePlant(offset, slope, fixed, dt=float(parts[2].dt))


# --------------------------------------------------------------------------------------------
# Level evaluators: θ ↦ SearchStep


class _RebuildLevel:
    """Build and solve the LMI problem afresh at every θ (any dependence on θ)."""

    path = SearchPath.REBUILD

    def __init__(self, build: PlantBuilder, solver: str) -> None:
        self.build = build
        self.solver = solver

    def __call__(self, theta: float) -> SearchStep:
        t0 = time.perf_counter()
        gp = self.build(theta)
        b = partition(gp.P, gp.nmeas, gp.ncon)
        s = _balanced(b)
        lmi = build_hinf_feasibility(
            s["A"], s["B1"], s["B2"], s["C1"], s["C2"], s["D11"], s["D12"], s["D21"],
            gamma=None, discrete=b.is_discrete,
        )  # fmt: skip
        # quiet: an inaccurate solve is expected near θ*; its level is proven, not trusted.
        report = solve(lmi.problem, self.solver, quiet=True)
        if not report.status.has_solution:
            return _step(theta, math.inf, time.perf_counter() - t0, report.status.value)
        level = lmi.gamma_value
        proven = _proof(_partition_of(s, b.dt), lmi, level)
        if level <= 1.0 < proven:
            proven = _resolved_proof(self.build, theta, self.solver)
        return _step(theta, level, time.perf_counter() - t0, report.status.value, proven)


class _ParametricLevel:
    """One compiled ``minimise γ`` LMI problem with θ as a cvxpy Parameter."""

    path = SearchPath.PARAMETRIC

    def __init__(self, affine: _AffinePlant, solver: str, fallback: _RebuildLevel) -> None:
        self.fallback = fallback
        self.theta = cp.Parameter(name="theta")
        blocks: dict[str, Any] = {}
        for name in _PARAM_BLOCKS:
            m0, m1 = affine.offset[name], affine.slope[name]
            blocks[name] = m0 + self.theta * m1 if np.any(m1) else m0
        self.lmi = build_hinf_feasibility(
            blocks["A"],
            blocks["B1"],
            affine.fixed["B2"],
            blocks["C1"],
            affine.fixed["C2"],
            blocks["D11"],
            affine.fixed["D12"],
            affine.fixed["D21"],
            gamma=None,
            discrete=affine.discrete,
        )
        self.solver = solver
        self.affine = affine

    def __call__(self, theta: float) -> SearchStep:
        t0 = time.perf_counter()
        self.theta.value = float(theta)
        # quiet: an inaccurate solve is expected near θ*; its level is proven, not trusted.
        report = solve(self.lmi.problem, self.solver, quiet=True)
        if not report.status.has_solution:
            # A backend failure on one θ is usually numerical (the scaling was fixed at the
            # bracket's mean); the same θ rebuilt with its own scaling decides instead.
            _log.info("parametric solve at θ = %.6g: %s; rebuilding", theta, report.status.value)
            return self.fallback(theta)
        level = self.lmi.gamma_value
        proven = _proof(self.affine.at(float(theta)), self.lmi, level)
        if level <= 1.0 < proven:
            proven = _resolved_proof(self.fallback.build, theta, self.solver)
        return _step(theta, level, time.perf_counter() - t0, report.status.value, proven)


class _RiccatiLevel:
    """Design a Glover–Doyle controller at every θ; the level is its recomputed closed loop."""

    path = SearchPath.RICCATI

    def __init__(self, build: PlantBuilder) -> None:
        self.build = build
        self.designs: dict[float, tuple[GeneralizedPlant, control.StateSpace, float]] = {}

    def __call__(self, theta: float) -> SearchStep:
        t0 = time.perf_counter()
        gp = self.build(theta)
        try:
            K = _synthesize(gp, "riccati")
        except (AssumptionViolation, NotStabilizable):
            raise  # Riccati cannot solve this problem at any θ: not a bisection verdict
        except LmiDesignError as exc:
            return _step(theta, math.inf, time.perf_counter() - t0, type(exc).__name__)
        level = closed_loop_norm(gp, K)
        self.designs[theta] = (gp, K, level)
        # The recomputed closed-loop norm is a certificate: it proves itself.
        return _step(theta, level, time.perf_counter() - t0, "riccati", level)


def _step(
    theta: float, level: float, seconds: float, status: str, proven: float = math.inf
) -> SearchStep:
    """A :class:`SearchStep`: feasible when the ``proven`` level is ≤ 1."""
    level = float(level) if np.isfinite(level) else math.inf
    proven = float(proven) if np.isfinite(proven) else math.inf
    step = SearchStep(float(theta), level, proven <= 1.0, seconds, status, proven)
    if level <= 1.0 < proven:
        _log.info(
            "θ = %.6g: solver level %.6g (%s) but its X, Y prove %.6g: counted infeasible",
            theta, level, status, proven,
        )  # fmt: skip
    else:
        _log.debug(
            "θ = %.6g: level %.6g, proven %.6g (%s) in %.3f s", theta, level, proven, status,
            seconds,
        )  # fmt: skip
    return step


# --------------------------------------------------------------------------------------------
# Synthesis and certificate


def _synthesize(
    gp: GeneralizedPlant,
    method: Literal["lmi", "riccati"],
    pole_region: LMIRegion | None = None,
) -> control.StateSpace:
    """A controller for ``‖lft(P, K)‖∞ ≤ 1`` from :func:`lmi_design.hinfsyn`.

    The suboptimal design at level 1 is asked for (not the optimum): it is the question the
    search poses, and away from the optimum the reconstruction is better conditioned.
    Imported here because ``hinfsyn`` lives beside this module in the package. A
    ``pole_region`` (LMI method) is imposed on the closed loop of the design.
    """
    from lmi_design import hinfsyn  # type: ignore[attr-defined]

    result = hinfsyn(gp.P, gp.nmeas, gp.ncon, method=method, gamma=1.0, pole_region=pole_region)
    return result.K


def closed_loop_norm(gp: GeneralizedPlant, K: control.StateSpace) -> float:
    """``‖lft(P, K)‖∞`` recomputed from scratch; ``inf`` when the closed loop is unstable.

    Parameters
    ----------
    gp : GeneralizedPlant
        The standard plant.
    K : control.StateSpace
        Controller, ``u = K y``.

    Returns
    -------
    float
        The H∞ norm of the closed loop (``math.inf`` if a pole has ``Re s ≥ 0``).
    """
    return float(hinfnorm(gp.closed_loop(K)).norm)


# --------------------------------------------------------------------------------------------
# The search


def _check_bracket(lo: object, hi: object, rtol: object) -> tuple[float, float, float]:
    try:
        lo_f, hi_f, rtol_f = float(lo), float(hi), float(rtol)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"lo, hi and rtol must be numbers; got {lo!r}, {hi!r}, {rtol!r}") from exc
    if not (math.isfinite(lo_f) and lo_f > 0):
        raise ValueError(f"lo must be a finite θ > 0; got {lo!r}")
    if not (math.isfinite(hi_f) and hi_f > lo_f):
        raise ValueError(f"hi must be finite and > lo = {lo_f:g}; got {hi!r}")
    if not (0 < rtol_f < 1):
        raise ValueError(f"rtol must be in (0, 1); got {rtol!r}")
    return lo_f, hi_f, rtol_f


def largest_weight_parameter(
    build_plant: PlantBuilder,
    lo: float,
    hi: float,
    *,
    rtol: float = 1e-3,
    method: Literal["lmi", "riccati"] = "lmi",
    parametric: bool | None = None,
    design: bool = True,
    backoff: float = 2e-3,
    max_backoff_attempts: int = 5,
    solver: str = "CLARABEL",
    pole_region: LMIRegion | None = None,
) -> WeightSearchResult:
    """Largest θ in ``[lo, hi]`` with a controller achieving ``‖lft(P(θ), K)‖∞ ≤ 1``.

    Geometric bisection on ``γ*(θ) ≤ 1`` (``γ*`` assumed non-decreasing in θ) until
    ``θ_infeasible/θ* ≤ 1 + rtol``, then (``design=True``) a controller at
    ``θ_d = θ*·(1 − backoff)`` certified by recomputing ``‖lft(P(θ_d), K)‖∞ ≤ 1``; each failed
    certificate doubles the back-off.

    Parameters
    ----------
    build_plant : callable
        ``θ ↦ GeneralizedPlant`` (e.g. built with
        :func:`lmi_design.standard_plant.build_generalized_plant`).
    lo, hi : float
        Bracket, ``0 < lo < hi``; ``lo`` must be feasible.
    rtol : float
        Relative width of the final bracket.
    method : {"lmi", "riccati"}
        LMI optimum of the projected H∞ LMIs per step, or a Riccati design per step.
    parametric : bool, optional
        LMI only. ``None``: use one compiled problem when ``P(θ)`` is affine in ``A, B1, C1,
        D11`` (and constant elsewhere), otherwise rebuild per step; ``True``: require it;
        ``False``: always rebuild.
    design : bool
        Return a certified controller at (just below) θ*.
    backoff : float
        Initial relative back-off of ``θ_d`` below θ*.
    max_backoff_attempts : int
        Certificate attempts before giving up (the result then has ``certified=False``).
    solver : str
        Conic solver for the LMIs (see :mod:`lmi_design.solvers`).
    pole_region : LMIRegion, optional
        LMI designs only: closed-loop pole region imposed on the certified controller (see
        :func:`lmi_design.lmi_synthesis.hinfsyn_lmi`), e.g. ``disk(0, π/T_s)`` for a controller
        to be run at sample time ``T_s``. The search for θ* itself is unconstrained.

    Returns
    -------
    WeightSearchResult

    Raises
    ------
    ValueError
        On a bad bracket, ``rtol``, ``method`` or ``backoff``.
    ParameterNotAffine
        ``parametric=True`` and ``P(θ)`` is not affine in the LMI parameters.
    NoFeasibleParameter
        ``lo`` is infeasible.

    Examples
    --------
    A stable resonance the control cannot reach: ``z = θ·w/(s² + 0.2s + 1)``, so
    ``γ*(θ) = θ·‖·‖∞`` and ``θ* = 2ζ√(1 − ζ²) ≈ 0.199`` for ζ = 0.1:

    >>> import control
    >>> from lmi_design.standard_plant import (ExogenousInput, Injection, PerformanceOutput,
    ...                                        build_generalized_plant)
    >>> G = control.ss([[0, 1], [-1, -0.2]], [[0, 0], [0, 1]], [[1, 0]], [[0, 0]],
    ...                inputs=["u", "d"], outputs=["y"])
    >>> def plant(theta):
    ...     return build_generalized_plant(
    ...         G, controls=["u"], measurements=["y"],
    ...         exogenous=[ExogenousInput("w", "d", theta),
    ...                    ExogenousInput("n", "y", 0.1, Injection.MEASUREMENT)],
    ...         performance=[PerformanceOutput("z", "y")])
    >>> res = largest_weight_parameter(plant, 0.01, 10.0, design=False)
    >>> round(res.theta, 3), res.path.value, res.status.value
    (0.199, 'parametric', 'converged')
    """
    lo, hi, rtol = _check_bracket(lo, hi, rtol)
    if method not in ("lmi", "riccati"):
        raise ValueError(f"method must be 'lmi' or 'riccati'; got {method!r}")
    if not (0 < backoff < 0.5):
        raise ValueError(f"backoff must be in (0, 0.5); got {backoff!r}")
    if method == "riccati" and parametric:
        raise ValueError("parametric=True applies to method='lmi' only")
    if pole_region is not None and (method != "lmi" or not isinstance(pole_region, LMIRegion)):
        raise ValueError(
            f"pole_region: expected an LMIRegion with method='lmi'; got {pole_region!r} "
            f"with method={method!r}"
        )

    level_at: Callable[[float], SearchStep]
    t_setup = time.perf_counter()
    if method == "riccati":
        level_at = _RiccatiLevel(build_plant)
    elif parametric is False:
        level_at = _RebuildLevel(build_plant, solver)
    else:
        try:
            level_at = _ParametricLevel(
                _affine_decomposition(build_plant, lo, hi),
                solver,
                _RebuildLevel(build_plant, solver),
            )
        except ParameterNotAffine as exc:
            if parametric:
                raise
            _log.info("%s; rebuilding the LMIs at every step", exc)
            level_at = _RebuildLevel(build_plant, solver)
    path: SearchPath = level_at.path  # type: ignore[attr-defined]
    setup_time_s = time.perf_counter() - t_setup if path is SearchPath.PARAMETRIC else 0.0

    steps: list[SearchStep] = []

    def evaluate(theta: float) -> bool:
        steps.append(level_at(theta))
        return steps[-1].feasible

    if not evaluate(lo):
        raise NoFeasibleParameter(lo, min(steps[-1].level, steps[-1].proven))
    if evaluate(hi):
        status, theta_ok, theta_bad = SearchStatus.UPPER_BOUND_FEASIBLE, hi, None
    else:
        status, theta_ok, theta_bad = SearchStatus.CONVERGED, lo, hi
        while theta_bad / theta_ok > 1.0 + rtol:
            mid = math.sqrt(theta_ok * theta_bad)
            if evaluate(mid):
                theta_ok = mid
            else:
                theta_bad = mid
    inaccurate = sum(s.status == "optimal_inaccurate" for s in steps)
    unproven = sum(s.level <= 1.0 < s.proven for s in steps)
    _log.info(
        "largest weight parameter %.6g (%s, %d steps, %d of them OPTIMAL_INACCURATE, decided by "
        "their proven levels; %s)",
        theta_ok, path.value, len(steps), inaccurate, status.value,
    )  # fmt: skip
    if unproven:
        # Not a warning: the bisection stays honest (θ* is a proven-feasible parameter), the
        # bracket is only wider than rtol on the side of the unproven steps.
        _log.info(
            "%d bisection steps had a solver level ≤ 1 their X, Y do not prove; counted "
            "infeasible, so θ* = %.6g may be low",
            unproven, theta_ok,
        )  # fmt: skip
    if not design:
        return WeightSearchResult(
            status,
            path,
            theta_ok,
            theta_bad,
            None,
            None,
            None,
            None,
            False,
            tuple(steps),
            setup_time_s,
        )
    if isinstance(level_at, _RiccatiLevel):
        gp, K, norm = level_at.designs[theta_ok]
        return WeightSearchResult(
            status, path, theta_ok, theta_bad, theta_ok, gp, K, norm, norm <= 1.0, tuple(steps)
        )
    result = _certified_design(
        build_plant, status, path, theta_ok, theta_bad, backoff, max_backoff_attempts, steps,
        pole_region,
    )  # fmt: skip
    return dataclasses.replace(result, setup_time_s=setup_time_s)


SINGULAR_BACKOFF_FACTOR: float = 4.0
"""The first design back-off is ``backoff`` times this on a singular plant (Riccati's
assumptions violated, e.g. the imaginary-axis zero of the pendulum's tracking plant).

There the level-1 rebuild needs more slack over ``γ*(θ_d)`` than a regular plant's: measured
on the tracking design at θ*·(1 − b), the rebuild's conic solve ends in a numerical error
(Clarabel NumericalError, step length 0 after ~22 iterations) at every rung of the
synthesis' ladder for ``b = 2e-3`` (slack 2.5e-3) and, run after run, intermittently at
``4e-3``; ``8e-3`` certified in every run tried.  Starting there saves the failed syntheses
(8 failed solves each) the doubling ladder spent first."""


def _certified_design(
    build_plant: PlantBuilder,
    status: SearchStatus,
    path: SearchPath,
    theta_ok: float,
    theta_bad: float | None,
    backoff: float,
    attempts: int,
    steps: list[SearchStep],
    pole_region: LMIRegion | None = None,
) -> WeightSearchResult:
    """LMI design at ``θ*·(1 − b)``, widening ``b`` until the closed loop certifies ≤ 1.

    ``b`` doubles after a controller that misses the certificate and quadruples after a
    synthesis that returned none (its rebuild solves failed or never gave a stable loop at
    any of its own back-offs): the latter is the singular problems' failure mode, where the
    slack of level 1 over the optimum, not a finer ladder, is what is missing.
    """
    b = backoff
    first = build_plant(theta_ok)
    if tuple(riccati_violations(partition(first.P, first.nmeas, first.ncon))):
        b = min(SINGULAR_BACKOFF_FACTOR * backoff, 0.5)
        _log.info("singular plant: first design back-off %.3g (×%g)", b, SINGULAR_BACKOFF_FACTOR)
    gp, K, norm, theta_d = None, None, math.inf, theta_ok
    for attempt in range(1, attempts + 1):
        theta_d = theta_ok * (1.0 - b)
        gp = build_plant(theta_d)
        widen = 2.0
        try:
            K = _synthesize(gp, "lmi", pole_region)
        except LmiDesignError as exc:
            no_controller = isinstance(exc, CertificateFailed) and not math.isfinite(
                exc.gamma_achieved
            )
            widen = 4.0 if no_controller else 2.0
            # Expected on singular plants close to θ* (and handled by backing off): INFO; a
            # design that never certifies is warned about below.
            expected = CertificateFailed | InfeasibleLMI | SolverFailed
            log = _log.info if isinstance(exc, expected) else _log.warning
            log("design at θ = %.6g failed (%s); backing off ×%g", theta_d, exc, widen)
            K, norm = None, math.inf
        else:
            norm = closed_loop_norm(gp, K)
        if norm <= 1.0:
            _log.info("certified at θ = %.6g: ‖T‖∞ = %.6g (attempt %d)", theta_d, norm, attempt)
            return WeightSearchResult(
                status, path, theta_ok, theta_bad, theta_d, gp, K, norm, True, tuple(steps)
            )
        b = min(widen * b, 0.5)
    _log.warning("no certified design below θ* = %.6g after %d attempts", theta_ok, attempts)
    return WeightSearchResult(
        status, path, theta_ok, theta_bad, theta_d, gp, K, norm, False, tuple(steps)
    )
