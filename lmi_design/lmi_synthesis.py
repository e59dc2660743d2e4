"""H∞ output-feedback synthesis by LMIs: optimal level, back-off, rebuild, certificate.

1. Checks: partition, finiteness, ``(A, B2)`` stabilisable and ``(C2, A)`` detectable.
2. Scaling: diagonal state balancing (:mod:`lmi_design.scaling`).
3. Optimal level: one solve of the projected LMIs (:func:`build_hinf_feasibility`, γ a variable).
   A solve without a bound on ``X, Y`` is tried first (singular problems need large ones), then
   bounded ones if the backend fails.
4. Rebuild: the plant's performance output is divided by the optimum (level ≈ 1), the states
   are transformed so that the optimal-level ``X`` and ``Y`` become equal and diagonal
   (:func:`lmi_design.scaling.pair_balancing`: variables of comparable size, which is what
   made every COMPleib problem certify), the level is backed off by ``δ`` and the
   linearised full LMI (:mod:`lmi_design.reconstruct`) is solved
   maximising the coupling margin of ``[[X, I], [I, Y]]`` under a bound on ``X, Y``; the
   controller follows from explicit formulas.
5. Certificate: ``lft(P, K)`` is closed on the **original** plant, checked for stability and its
   ``‖·‖∞`` recomputed; it must be ``≤ γ(1 + δ)(1 + 1e-3)``.  On failure ``δ`` is widened ×4.

``D22 ≠ 0`` is handled by a loop shift: the design runs on ``D22 = 0`` and
``K = K̃ (I + D22 K̃)⁻¹``.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import control
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, certify_hinf
from lmi_design.errors import CertificateFailed, InfeasibleLMI
from lmi_design.hinf_lmi import build_hinf_feasibility
from lmi_design.partition import PlantPartition, partition
from lmi_design.reconstruct import build_rebuild_problem, controller_from_variables
from lmi_design.result import Diagnostics, HinfResult, SynthesisStatus
from lmi_design.scaling import (
    balancing_scaling,
    pair_balancing,
    scale_performance,
    scale_states,
    transform_states,
)
from lmi_design.solvers import SolveStatus, solve

_log = logging.getLogger(__name__)

_LEVEL_BOUNDS: tuple[float | None, ...] = (None, 1e6, 1e4)
"""Bounds on ``X, Y`` tried, in order, for the optimal-level solve."""


@dataclasses.dataclass
class _Clock:
    build_s: float = 0.0
    solve_s: float = 0.0

    def add(self, total_s: float, solve_s: float) -> None:
        self.solve_s += solve_s
        self.build_s += max(total_s - solve_s, 0.0)


def _level_solve(
    b: PlantPartition, bound: float | None, solver: str, clock: _Clock
) -> tuple[float, SolveStatus, np.ndarray, np.ndarray]:
    t0 = time.perf_counter()
    lmi = build_hinf_feasibility(
        b.A, b.B1, b.B2, b.C1, b.C2, b.D11, b.D12, b.D21,
        gamma=None, discrete=b.is_discrete, bound=bound,
    )  # fmt: skip
    report = solve(lmi.problem, solver)
    clock.add(time.perf_counter() - t0, report.solve_time_s)
    if not report.status.has_solution:
        _log.info("optimal-level solve with bound %s: %s", bound, report.raw_status)
        return np.inf, report.status, np.empty((0, 0)), np.empty((0, 0))
    return lmi.gamma_value, report.status, alg.value(lmi.X), alg.value(lmi.Y)


def _optimal_level(
    bs: PlantPartition, solver: str, clock: _Clock, *, refine: bool
) -> tuple[float, SolveStatus, np.ndarray, np.ndarray]:
    """Optimal level with its ``X, Y`` (coordinates of ``bs``).

    The first solve that succeeds (bounds of :data:`_LEVEL_BOUNDS` in turn) is refined once on
    the plant transformed by the pair-balancing similarity of its ``X, Y``; the lower of the two
    levels is kept (both are feasible points). Measured: S&P 2.11 from 8.4e-4 to 1.1e-4 above
    SLICOT's certified level, a 11-state random plant from 1.4e-4 to 2.5e-5.  Only for regular
    problems (``refine``): for singular ones the optimum is an infimum, and a level closer to it
    made the rebuild need a back-off up to 100× wider (COMPleib DIS4, HE1).
    """
    status = SolveStatus.SOLVER_ERROR
    for bound in _LEVEL_BOUNDS:
        level, status, X, Y = _level_solve(bs, bound, solver, clock)
        if status.has_solution:
            break
    else:
        raise InfeasibleLMI(None, status.value, solver)
    # Refinement plant: performance scaled by the first level (so γ ≈ 1 and the strictness
    # margin means the same at every level) and states pair-balanced; its level-one variables
    # are level·X and Y/level.
    T = _variable_balancing(level * X, Y / level) if refine else None
    if T is None:
        return level, status, X, Y
    refined = transform_states(scale_performance(bs, level), T)
    ratio, status2, X2, Y2 = _level_solve(refined, bound, solver, clock)
    if status2.has_solution and ratio < 1.0:
        T_inv = np.linalg.inv(T)
        return level * ratio, status2, T @ X2 @ T.T / level, T_inv.T @ Y2 @ T_inv * level
    return level, status, X, Y


def _variable_balancing(X: np.ndarray, Y: np.ndarray) -> np.ndarray | None:
    """The balancing similarity of the pair, or ``None`` if it is not usable (X, Y not SPD)."""
    try:
        T, sigma = pair_balancing(X, Y)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > 1e10:
        return None
    _log.info("variable balancing: σ in [%.3g, %.3g]", sigma.min(), sigma.max())
    return T


def _loop_shift(K: control.StateSpace, D22: np.ndarray) -> control.StateSpace:
    """Controller for the plant with ``D22``: ``u = K̃ (y − D22 u)``."""
    if not np.any(D22):
        return K
    return control.feedback(K, control.ss([], [], [], D22, K.dt), sign=-1)


def hinfsyn_lmi(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    gamma: float | None = None,
    solver: str = "CLARABEL",
    backoff: float = 3e-4,
    max_retries: int = 6,
    balance_variables: bool = True,
) -> HinfResult:
    """H∞ synthesis by LMIs (see the module doc for the steps); use :func:`lmi_design.hinfsyn`.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, continuous or discrete.
    nmeas, ncon : int
        Numbers of measurements (last outputs) and controls (last inputs).
    gamma : float, optional
        Requested level (suboptimal design); ``None`` for the optimum. The optimum is computed
        first (a level below it raises :class:`InfeasibleLMI` with both numbers); the rebuild
        then rebuilds the controller at the requested level (all of its slack; smaller back-offs
        from the optimum only if that fails) and certifies it against the requested level. ``gamma_lmi`` of the result is the optimum.
    solver : str
        Conic backend.
    backoff : float
        First relative back-off ``δ`` from the optimal level (a requested level is tried first).
    max_retries : int
        Number of widenings of ``δ`` (×4 each) before :class:`CertificateFailed`.
    balance_variables : bool
        Before the rebuild, apply the state similarity that makes the optimal-level ``X`` and
        ``Y`` equal and diagonal (:func:`lmi_design.scaling.pair_balancing`), so the rebuild
        SDP has variables of comparable size.

    Raises
    ------
    PartitionError, NonFiniteData, NotStabilizable
        Bad plant.
    InfeasibleLMI
        The requested ``gamma`` is below the optimum (or the solver failed).
    CertificateFailed
        No rebuilt controller passed the closed-loop certificate.
    """
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: expected a finite level > 0 or None; got {gamma!r}")
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    violations = tuple(riccati_violations(b))
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    t = balancing_scaling(b0)
    bs = scale_states(b0, t)
    clock = _Clock()

    S = np.diag(t)  # x = S x̃ from the original to the rebuild coordinates
    level, level_status, X1, Y1 = _optimal_level(bs, solver, clock, refine=not violations)
    if gamma is not None and level > gamma:
        raise InfeasibleLMI(float(gamma), "infeasible", solver, optimal_level=level)
    # Relative back-offs from the optimum. A requested level is a suboptimal design: rebuild at
    # that level first, using all the slack it gives (near the optimum the controller's poles
    # run off to infinity: a barely backed-off rebuild can put them far above any sampling
    # rate), and fall back to smaller back-offs only if that rebuild fails to certify.
    deltas = [backoff * 4.0**k for k in range(max_retries + 1)]
    if gamma is not None:
        cap = float(gamma) / level - 1.0
        deltas = [cap, *sorted((d for d in deltas if d < cap), reverse=True)]
    bp = scale_performance(bs, level)
    # In the performance-scaled plant the level-one variables are level·X1 and Y1/level.
    T = _variable_balancing(level * X1, Y1 / level) if balance_variables else None
    if T is not None:
        bp = transform_states(bp, T)
        S = S @ T
        Xb = np.linalg.solve(T, np.linalg.solve(T, level * X1).T)
        Yb = T.T @ (Y1 / level) @ T
    else:
        Xb, Yb = level * X1, Y1 / level
    size = max(np.linalg.eigvalsh((Xb + Xb.T) / 2)[-1], np.linalg.eigvalsh((Yb + Yb.T) / 2)[-1])
    bound = 10.0 * size

    last_norm, attempts = np.inf, 0
    # A bound too tight for the backed-off level shows as a failed certificate at every δ: the
    # whole ladder is repeated once with a looser bound.
    ladder = [(f, d) for f in (1.0, 1e3) for d in deltas]
    rebuild, rebuild_bound = None, 0.0
    for attempt, (factor, delta) in enumerate(ladder):
        attempts = attempt + 1
        if rebuild is None or rebuild_bound != bound * factor:
            rebuild_bound = bound * factor
            t0 = time.perf_counter()
            rebuild = build_rebuild_problem(bp, bound=rebuild_bound)
            clock.add(time.perf_counter() - t0, 0.0)
        rebuild.gamma.value = 1.0 + delta
        t0 = time.perf_counter()
        report = solve(rebuild.problem, solver)
        clock.add(time.perf_counter() - t0, report.solve_time_s)
        margin = float(alg.value(rebuild.margin))
        if not report.status.has_solution or not margin > 0:
            _log.info("rebuild at δ = %.2e: %s, margin %s", delta, report.raw_status, margin)
            continue
        values = rebuild.variables.values()
        cm = controller_from_variables(bp, values)
        K = _loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b.D22)
        # A requested level is what the controller must meet; otherwise the backed-off one.
        cert = certify_hinf(P, K, level * (1.0 + delta) if gamma is None else float(gamma))
        last_norm = cert.norm
        _log.info(
            "δ = %.2e: stable %s, ‖T‖∞/γ_lmi − 1 = %.3e, cond(I − XY) = %.2e",
            delta, cert.stable, cert.norm / level - 1.0, cm.cond_I_minus_XY,
        )  # fmt: skip
        if not cert.passed:
            continue
        if gamma is not None:
            status = SynthesisStatus.SUBOPTIMAL
        elif level_status is SolveStatus.OPTIMAL_INACCURATE:
            status = SynthesisStatus.OPTIMAL_INACCURATE
        elif violations:
            status = SynthesisStatus.SUBOPTIMAL_SINGULAR
        else:
            status = SynthesisStatus.OPTIMAL
        # Back to the original plant: the performance scaling z' = z/level maps a closed-loop
        # Lyapunov matrix 𝒳' to level·𝒳' (so X = X'/level, Y = level·Y'), and the state
        # similarity x = S x̃ maps X̃ to S X̃ Sᵀ and Ỹ to S⁻ᵀ Ỹ S⁻¹.
        S_inv = np.linalg.inv(S)
        X = S @ values["X"] @ S.T / level
        Y = S_inv.T @ values["Y"] @ S_inv * level
        return HinfResult(
            K=K,
            gamma=float(cert.norm),
            gamma_lmi=float(level),
            closed_loop=cert.closed_loop,
            status=status,
            method="lmi",
            X=X,
            Y=Y,
            solver=solver.upper(),
            build_time_s=clock.build_s,
            solve_time_s=clock.solve_s,
            diagnostics=Diagnostics(
                backoff=delta,
                certification_retries=attempt,
                cond_rebuild=cm.cond_I_minus_XY,
                coupling_margin=margin,
                solver_status=level_status.value,
                assumptions_violated=violations,
            ),
        )
    raise CertificateFailed(
        level * (1.0 + deltas[-1]) * (1 + CERTIFICATE_RTOL), last_norm, attempts
    )
