"""H2 output-feedback synthesis: LMIs (Scherer–Gahinet–Chilali) and the Riccati reference.

LMI (SGC 1997 §IV): with the transformed closed loop ``(𝐏, 𝐀, 𝐁, 𝐂, 𝐃)`` of
:mod:`lmi_design.reconstruct` (``𝐏 = Πᵀ𝒳Π``, ``𝐀 = Πᵀ𝒳𝒜Π``, ``𝐁 = Πᵀ𝒳ℬ``, ``𝐂 = 𝒞Π``),
``‖lft(P, K)‖₂² < trace(W)`` for some controller iff, continuous time,

.. math::

    \\begin{bmatrix} \\mathbf{A} + \\mathbf{A}^T & \\mathbf{B} \\\\ \\mathbf{B}^T & -I
    \\end{bmatrix} \\prec 0,\\quad
    \\begin{bmatrix} W & \\mathbf{C} \\\\ \\mathbf{C}^T & \\mathbf{P} \\end{bmatrix} \\succ 0,\\quad
    \\mathbf{D} = D_{11} + D_{12}\\hat D D_{21} = 0 ,

or, discrete time (the controllability-Gramian form ``𝒳⁻¹ ≻ 𝒜𝒳⁻¹𝒜ᵀ + ℬℬᵀ``,
``W ≻ 𝒞𝒳⁻¹𝒞ᵀ + 𝒟𝒟ᵀ`` after Schur complements and the congruences ``diag(𝒳Π, 𝒳Π, I)`` for the first LMI and
``diag(I, 𝒳Π, I)`` for the second;
``𝐃`` is free: a discrete H2 norm counts the feedthrough)

.. math::

    \\begin{bmatrix} \\mathbf{P} & \\mathbf{A} & \\mathbf{B} \\\\ \\mathbf{A}^T & \\mathbf{P} & 0
    \\\\ \\mathbf{B}^T & 0 & I \\end{bmatrix} \\succ 0,\\quad
    \\begin{bmatrix} W & \\mathbf{C} & \\mathbf{D} \\\\ \\mathbf{C}^T & \\mathbf{P} & 0
    \\\\ \\mathbf{D}^T & 0 & I \\end{bmatrix} \\succ 0 .

As for H∞, one solve gives the optimum ``ν* = min trace W``; the controller is rebuilt at
``trace W ≤ ν*(1 + δ)`` maximising the coupling margin, and certified by recomputing
``‖lft(P, K)‖₂``.

Riccati, continuous (Zhou, Doyle & Glover 1996, Thm 14.7, with cross terms): ``X₂``
stabilising solution of
``AᵀX + XA − (XB₂ + C₁ᵀD₁₂)(D₁₂ᵀD₁₂)⁻¹(B₂ᵀX + D₁₂ᵀC₁) + C₁ᵀC₁ = 0``, ``Y₂`` of the dual,
``F = −(D₁₂ᵀD₁₂)⁻¹(B₂ᵀX₂ + D₁₂ᵀC₁)``, ``L = −(Y₂C₂ᵀ + B₁D₂₁ᵀ)(D₂₁D₂₁ᵀ)⁻¹`` and
``K = [[A + B₂F + LC₂, −L], [F, 0]]``.

Riccati, discrete (the same separation with the current measurement used, as in Chen &
Francis, *Optimal Sampled-Data Control Systems*, 1995, ch. 6): ``X`` the stabilising DARE
solution of ``(A, B₂, C₁ᵀC₁, D₁₂ᵀD₁₂, C₁ᵀD₁₂)``, ``R = D₁₂ᵀD₁₂ + B₂ᵀXB₂``,
``F = −R⁻¹(B₂ᵀXA + D₁₂ᵀC₁)``, ``F₀ = −R⁻¹(B₂ᵀXB₁ + D₁₂ᵀD₁₁)`` (completing the square in
``u`` leaves ``‖R^{1/2}(u − Fx − F₀w)‖²``); ``Y`` the filter DARE solution of
``(Aᵀ, C₂ᵀ, B₁B₁ᵀ, D₂₁D₂₁ᵀ, B₁D₂₁ᵀ)``, ``S = C₂YC₂ᵀ + D₂₁D₂₁ᵀ``,
``L = −(AYC₂ᵀ + B₁D₂₁ᵀ)S⁻¹``; the optimal estimate of ``Fx_k + F₀w_k`` from ``y_0 … y_k`` gives
``L₀ = (FYC₂ᵀ + F₀D₂₁ᵀ)S⁻¹`` and ``K = [[A + B₂F + LC₂ − B₂L₀C₂, B₂L₀ − L], [F − L₀C₂, L₀]]``.
``D22 ≠ 0`` is loop-shifted on every path (``K = K̃(I + D22K̃)⁻¹``).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Literal

import control
import cvxpy as cp
import numpy as np
import scipy.linalg

from lmi_design import _algebra as alg
from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, certify_h2
from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    SolverFailed,
    solve_failure,
)
from lmi_design.partition import PlantPartition, partition
from lmi_design.reconstruct import (
    LinearisedVariables,
    closed_loop_blocks,
    controller_from_variables,
)
from lmi_design.result import H2Result, SynthesisStatus
from lmi_design.scaling import (
    balancing_scaling,
    pair_balancing,
    scale_states,
    transform_states,
    usable_pair_balancing,
)
from lmi_design.solvers import STRICTNESS, SolveStatus, margin_solve_options, solve

_log = logging.getLogger(__name__)


def _h2_constraints(
    b: PlantPartition, v: LinearisedVariables, W: cp.Variable, strictness: float = STRICTNESS
) -> list:
    """The H2 LMIs of the module doc, strict by ``strictness`` (0: their closure)."""
    P, A, B, C, D = closed_loop_blocks(b, v)
    n2, m1, p1 = 2 * b.n, b.m1, b.p1
    if b.is_discrete:
        Z = np.zeros
        lyap_d = alg.sym(
            alg.bmat([[P, A, B], [A.T, P, Z((n2, m1))], [B.T, Z((m1, n2)), np.eye(m1)]])
        )
        gram_d = alg.sym(
            alg.bmat([[W, C, D], [C.T, P, Z((n2, m1))], [D.T, Z((m1, n2)), np.eye(m1)]])
        )
        return [
            lyap_d >> strictness * np.eye(2 * n2 + m1),
            gram_d >> strictness * np.eye(p1 + n2 + m1),
        ]
    lyap = alg.sym(alg.bmat([[A + A.T, B], [B.T, -np.eye(m1)]]))
    gram = alg.sym(alg.bmat([[W, C], [C.T, P]]))
    return [
        lyap << -strictness * np.eye(n2 + m1),
        gram >> strictness * np.eye(p1 + n2),
        D == 0,
    ]


@dataclasses.dataclass(frozen=True)
class _Trace:
    """An optimal-trace solve: ``ν`` = ``min trace W`` on ``plant`` (the plant the rebuild is
    posed on: ``bs`` with its exogenous input divided by ``w_scale`` and, discrete, its states
    pair-balanced), so ``ν·w_scale²`` is the squared H2 level of the original plant.  Neither
    change moves the controller: ``u = K y`` does not see ``w``'s scale, nor the state basis."""

    nu: float
    status: SolveStatus
    size: float
    solve_s: float
    plant: PlantPartition
    w_scale: float = 1.0

    @property
    def level(self) -> float:
        """``min trace W`` of the original plant (the squared H2 level)."""
        return self.nu * self.w_scale**2


def _scale_w(b: PlantPartition, scale: float) -> PlantPartition:
    """``b`` with the exogenous input ``w`` divided by ``scale`` (``‖T_zw‖₂`` too)."""
    return dataclasses.replace(b, B1=b.B1 / scale, D11=b.D11 / scale, D21=b.D21 / scale)


def _trace_solve(
    b: PlantPartition, solver: str, eps: float, *, quiet: bool = False
) -> tuple[float, SolveStatus, np.ndarray, np.ndarray, float]:
    """``min trace W`` on ``b``: ``(ν, status, X, Y, solve time)``; ``ν = inf`` on failure."""
    v = LinearisedVariables.create(b.n, b.m2, b.p2)
    W = cp.Variable((b.p1, b.p1), symmetric=True, name="W")
    problem = cp.Problem(cp.Minimize(cp.trace(W)), _h2_constraints(b, v, W, strictness=eps))
    report = solve(problem, solver, quiet=quiet)
    if not report.status.has_solution:
        _log.info("H2 optimal-trace solve: %s", report.raw_status)
        return np.inf, report.status, np.empty((0, 0)), np.empty((0, 0)), report.solve_time_s
    X, Y = alg.value(v.X), alg.value(v.Y)
    return float(problem.value), report.status, (X + X.T) / 2, (Y + Y.T) / 2, report.solve_time_s


def _strictly_proper_dh(b: PlantPartition, Dh: np.ndarray) -> np.ndarray:
    """``D̂`` (m2, p2) corrected so that ``D11 + D12 D̂ D21 = 0`` holds beyond solver precision.

    With ``D12`` of full column rank and ``D21`` of full row rank the solution is unique,
    ``D̂ = −D12⁺ D11 D21⁺``, and taken as such: exactly 0 when ``D11 = 0`` (a least-squares
    correction of the solver's ``D̂`` left ~1e-17 entries, which the loop shift carried into
    the closed loop's ``D`` and :func:`lmi_design.norms.h2norm` rightly counted as an infinite
    H2 norm: pendulum combined design).  Otherwise the least-squares correction of ``D̂``."""
    pinv12, pinv21 = np.linalg.pinv(b.D12), np.linalg.pinv(b.D21)
    if np.linalg.matrix_rank(b.D12) == b.m2 and np.linalg.matrix_rank(b.D21) == b.p2:
        if not np.any(b.D11):
            return np.zeros_like(Dh)
        return -pinv12 @ b.D11 @ pinv21
    residual = b.D11 + b.D12 @ Dh @ b.D21
    return Dh - pinv12 @ residual @ pinv21


def _size(X: np.ndarray, Y: np.ndarray) -> float:
    return float(max(np.linalg.eigvalsh(X)[-1], np.linalg.eigvalsh(Y)[-1]))


_W_SCALES = (1.0, 10.0, 100.0)
"""Divisors of the exogenous input tried in turn for the first discrete optimal-trace solve."""


def _optimal_trace(bs: PlantPartition, solver: str) -> _Trace:
    """``min trace W`` on a state-balanced plant (discrete: :func:`_discrete_optimal_trace`)."""
    if bs.is_discrete:
        return _discrete_optimal_trace(bs, solver)
    # Continuous: the margin costs < 1e-5 on SGC Example 7 and the golden value was taken with
    # it. The rebuild, which must prove something, keeps the strict margin at a backed-off level.
    nu, status, X, Y, solve_s = _trace_solve(bs, solver, STRICTNESS, quiet=True)
    if status is SolveStatus.OPTIMAL:
        return _Trace(nu, status, _size(X, Y), solve_s, bs)
    # Not converged: the discrete path's rescaled solves (w divided by the level, states
    # pair-balanced on the first solution).  Pendulum combined design (integrator at s = 0,
    # weight pole at −0.03): this solve ends in solver_error; the first closure solve is
    # OPTIMAL_INACCURATE 1.8e-3 above the Riccati optimum, its rescaled re-solve OPTIMAL 5.9e-5
    # above.
    _log.info("continuous H2 optimal-trace solve: %s; re-solving rescaled", status.value)
    found = _discrete_optimal_trace(bs, solver)
    return dataclasses.replace(found, solve_s=found.solve_s + solve_s)


def _discrete_optimal_trace(bs: PlantPartition, solver: str) -> _Trace:
    """The discrete optimum: a first solve, then a re-solve in normalised coordinates (also
    the continuous fallback when its one strict solve does not converge).

    The optimum is an infimum over the closure of the strict LMIs, and the margin biases it
    (measured: ε = 1e-6 put two ZOH-sampled plants 1.5e-4 above the DARE optimum, ε = 0 within
    2e-5), so the closure is solved.  Why not in one solve (ZOH ``random_plant(10, 1000)``,
    dt = 0.1 s, H2 level 28.77, the benchmark's uncertified order-10 plant): Clarabel stops
    with ``NumericalError`` at iteration ~15, the trace still 2.6× the optimum — with ε = 0 or
    1e-6, chordal decomposition on or off, on the plant or its dual, and with ``X, Y`` bounded
    by 1e2–1e4; dividing the performance output by the level does not help either.  The
    controllability-Gramian variables scale with ``w``: with ``w`` divided by the level
    (trace ≈ 1) the solve succeeds (``OPTIMAL_INACCURATE``, 1.1e-3 above the DARE optimum),
    and a second solve on the states pair-balanced from that solution
    (:func:`lmi_design.scaling.pair_balancing`: ``X, Y`` equal and diagonal, σ over 1–2e3)
    converges (``OPTIMAL``, 2.9e-5 above; random_plant(10, 1001): 9.3e-6 → 6.6e-7).  The level
    is not known before the first solve: ``w`` is divided by :data:`_W_SCALES` in turn until
    one succeeds, then by the level that solve found.  The second solve is kept when it
    succeeds and does not raise the trace.
    """
    status = SolveStatus.SOLVER_ERROR
    solve_s = 0.0
    for scale in _W_SCALES:
        nu, status, X, Y, t = _trace_solve(_scale_w(bs, scale), solver, 0.0, quiet=True)
        solve_s += t
        if status.has_solution:
            break
    else:
        raise solve_failure(None, status.value, solver, "H2 optimal-trace solve")
    first = _Trace(nu, status, _size(X, Y), solve_s, _scale_w(bs, scale), scale)
    if not nu > 0:
        return first
    w_scale = scale * float(np.sqrt(nu))
    balanced = usable_pair_balancing(X, Y)
    if balanced is None:
        return first
    T, sigma = balanced
    plant = transform_states(_scale_w(bs, w_scale), T)
    nu2, status2, X2, Y2, t2 = _trace_solve(plant, solver, 0.0, quiet=True)
    solve_s += t2
    _log.info(
        "H2 rescaled: w / %.3g, σ in [%.3g, %.3g]: %s, trace %.6g (first %s, %.6g)",
        w_scale, sigma.min(), sigma.max(), status2.value, nu2 * w_scale**2,
        status.value, first.level,
    )  # fmt: skip
    if status2.has_solution and nu2 * w_scale**2 <= first.level:
        # The rebuild is posed on coordinates balanced on *this* solution (X, Y → Σ, σ over
        # 1–277 on random_plant(10, 1000), where this solve's X, Y span 0.12–1.9e3): there its
        # margin solve at δ = 1e-3 converges (certified 2.3e-4 above the optimum); on the
        # first solution's coordinates it failed (NumericalError) at every δ up to 6.4e-3.
        try:
            T2, sigma2 = pair_balancing(X2, Y2)
        except np.linalg.LinAlgError:
            T2 = None
        if T2 is not None and np.all(np.isfinite(T2)) and np.linalg.cond(T2) < 1e10:
            return _Trace(
                nu2, status2, float(sigma2.max()), solve_s, transform_states(plant, T2), w_scale
            )
        return _Trace(nu2, status2, _size(X2, Y2), solve_s, plant, w_scale)
    if status is SolveStatus.OPTIMAL_INACCURATE:
        _log.warning("discrete H2 optimum from an OPTIMAL_INACCURATE solve (trace %.6g)", nu)
    return dataclasses.replace(first, solve_s=solve_s)


def h2_lmi_optimum(
    P: control.StateSpace, nmeas: int, ncon: int, *, solver: str = "CLARABEL"
) -> tuple[float, SolveStatus]:
    """Optimal H2 level ``sqrt(min trace W)`` of the LMI (no controller rebuilt) and its status."""
    b = partition(P, nmeas, ncon)
    bs = scale_states(dataclasses.replace(b, D22=np.zeros_like(b.D22)), balancing_scaling(b))
    found = _optimal_trace(bs, solver)
    return float(np.sqrt(found.level)), found.status


def h2syn_lmi(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    solver: str = "CLARABEL",
    backoff: float = 1e-4,
    max_retries: int = 5,
) -> H2Result:
    """H2-optimal controller by LMIs (continuous or discrete plants); see the module doc.

    Raises
    ------
    InfeasibleLMI
        No controller makes ``D11 + D12 D_K D21 = 0`` (infinite H2 norm).
    SolverFailed
        The optimal-trace solve, or every rebuild solve, failed without a verdict (nothing
        proven).
    CertificateFailed
        No rebuilt controller passed the closed-loop check.
    """
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    t = balancing_scaling(b)
    bs = scale_states(dataclasses.replace(b, D22=np.zeros_like(b.D22)), t)
    build_s = solve_s = 0.0

    t0 = time.perf_counter()
    found = _optimal_trace(bs, solver)
    solve_s += found.solve_s
    build_s += time.perf_counter() - t0 - found.solve_s
    # The rebuild is posed where the optimum was found (discrete: w scaled, states balanced);
    # the controller it gives is the original plant's (see _Trace).
    nu, first_status, size, w_scale = found.nu, found.status, found.size, found.w_scale
    bs = found.plant

    v2 = LinearisedVariables.create(bs.n, bs.m2, bs.p2)
    W2 = cp.Variable((bs.p1, bs.p1), symmetric=True, name="W")
    level = cp.Parameter(pos=True)
    margin = cp.Variable()
    n = bs.n
    coupling = cp.bmat([[v2.X, np.eye(n)], [np.eye(n), v2.Y]])
    bound = 10.0 * size
    second = cp.Problem(
        cp.Maximize(margin),
        [
            *_h2_constraints(bs, v2, W2),
            cp.trace(W2) <= level,
            coupling >> margin * np.eye(2 * n),
            v2.X << bound * np.eye(n),
            v2.Y << bound * np.eye(n),
        ],
    )
    last = np.inf
    rebuilt = False  # whether any rebuild solve gave a controller to certify
    last_status = "not solved"
    for attempt in range(max_retries + 1):
        delta = backoff * 4.0**attempt
        level.value = nu * (1 + delta)
        t0 = time.perf_counter()
        # The margin is a conditioning aid, not a level: solved to the rebuild's gap (as the H∞
        # rebuild, lmi_design.solvers.MARGIN_SOLVE_OVERRIDES); a failure is the next δ's cue.
        rep = solve(second, solver, quiet=True, **margin_solve_options(solver))
        build_s += max(time.perf_counter() - t0 - rep.solve_time_s, 0.0)
        solve_s += rep.solve_time_s
        if not rep.status.has_solution:
            _log.info("H2 rebuild at δ = %.1e: %s", delta, rep.raw_status)
            last_status = rep.raw_status
            continue
        rebuilt = True
        values = v2.values()
        if not b.is_discrete:
            # 𝐃 = 0 holds to solver precision only; remove the residual exactly (least squares
            # in D̂) so the closed loop is strictly proper and its H2 norm finite.
            values["Dh"] = _strictly_proper_dh(bs, values["Dh"])
        cm = controller_from_variables(bs, values)
        K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b.D22)
        cert = certify_h2(P, K, w_scale * np.sqrt(nu * (1 + delta)))
        last = cert.norm
        if cert.passed:
            status = (
                SynthesisStatus.OPTIMAL_INACCURATE
                if first_status is SolveStatus.OPTIMAL_INACCURATE
                else SynthesisStatus.SUBOPTIMAL_SINGULAR
                if riccati_violations(b)
                else SynthesisStatus.OPTIMAL
            )
            return H2Result(
                K, cert.norm, float(w_scale * np.sqrt(nu)), cert.closed_loop, status, "lmi",
                solver.upper(), build_s, solve_s,
            )  # fmt: skip
        _log.info("H2 rebuild at δ = %.1e: ‖T‖₂ = %.6g, stable %s", delta, cert.norm, cert.stable)
    if not rebuilt:
        # No rebuild solve returned anything: nothing was certified or refuted, and the
        # optimal-trace level itself is unconfirmed (pendulum combined design sampled at 2 ms).
        raise SolverFailed(
            float(w_scale * np.sqrt(nu)), last_status, solver.upper(), "H2 rebuild solve",
            "try method='riccati' (regular plants) or another solver",
        )  # fmt: skip
    raise CertificateFailed(w_scale * np.sqrt(nu) * (1 + CERTIFICATE_RTOL), last, max_retries + 1)


def _continuous_lqg(b: PlantPartition) -> control.StateSpace:
    R = b.D12.T @ b.D12
    X2 = scipy.linalg.solve_continuous_are(b.A, b.B2, b.C1.T @ b.C1, R, s=b.C1.T @ b.D12)
    F = -np.linalg.solve(R, b.B2.T @ X2 + b.D12.T @ b.C1)
    Rt = b.D21 @ b.D21.T
    Y2 = scipy.linalg.solve_continuous_are(b.A.T, b.C2.T, b.B1 @ b.B1.T, Rt, s=b.B1 @ b.D21.T)
    L = -np.linalg.solve(Rt, (Y2 @ b.C2.T + b.B1 @ b.D21.T).T).T
    return control.ss(b.A + b.B2 @ F + L @ b.C2, -L, F, np.zeros((b.m2, b.p2)))


def _discrete_lqg(b: PlantPartition) -> control.StateSpace:
    """The discrete H2-optimal controller from two DAREs (module doc), ``D22 = 0``."""
    A, B1, B2, C1, C2 = b.A, b.B1, b.B2, b.C1, b.C2
    X = scipy.linalg.solve_discrete_are(A, B2, C1.T @ C1, b.D12.T @ b.D12, s=C1.T @ b.D12)
    R = b.D12.T @ b.D12 + B2.T @ X @ B2
    F = -np.linalg.solve(R, B2.T @ X @ A + b.D12.T @ C1)
    F0 = -np.linalg.solve(R, B2.T @ X @ B1 + b.D12.T @ b.D11)
    Y = scipy.linalg.solve_discrete_are(A.T, C2.T, B1 @ B1.T, b.D21 @ b.D21.T, s=B1 @ b.D21.T)
    S = C2 @ Y @ C2.T + b.D21 @ b.D21.T
    L = -np.linalg.solve(S, (A @ Y @ C2.T + B1 @ b.D21.T).T).T
    L0 = np.linalg.solve(S, (F @ Y @ C2.T + F0 @ b.D21.T).T).T
    return control.ss(A + B2 @ F + L @ C2 - B2 @ L0 @ C2, B2 @ L0 - L, F - L0 @ C2, L0, b.dt)


def h2syn_riccati(P: control.StateSpace, nmeas: int, ncon: int) -> H2Result:
    """H2-optimal (LQG) controller from two algebraic Riccati equations; see the module doc.

    Continuous plants need ``D11 = 0`` (else the H2 norm is infinite for every controller);
    discrete plants may have ``D11 ≠ 0``.  ``D22 ≠ 0`` is loop-shifted.

    Raises
    ------
    AssumptionViolation
        D12/D21 rank, imaginary-axis (discrete: unit-circle) zeros, ``D11 ≠ 0`` (continuous).
    """
    start = time.perf_counter()
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    violations = riccati_violations(b)
    if violations:
        raise AssumptionViolation(violations[0], "; ".join(violations))
    if not b.is_discrete and np.any(b.D11):
        raise AssumptionViolation("D11 = 0", "a continuous H2 norm needs a strictly proper loop")
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    K = alg.loop_shift(_discrete_lqg(b0) if b.is_discrete else _continuous_lqg(b0), b.D22)
    cert = certify_h2(P, K, np.inf)
    if not cert.stable:
        raise CertificateFailed(np.inf, cert.norm, 1)
    return H2Result(
        K, cert.norm, cert.norm, cert.closed_loop, SynthesisStatus.OPTIMAL, "riccati", "scipy",
        0.0, time.perf_counter() - start,
    )  # fmt: skip


def h2syn(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    method: Literal["lmi", "riccati"] = "lmi",
    solver: str = "CLARABEL",
) -> H2Result:
    """H2-optimal output feedback ``min_K ‖lft(P, K)‖₂`` (``u = K y``), certified.

    Examples
    --------
    >>> import control
    >>> P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [0.0], [1.0]],
    ...                [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    >>> abs(h2syn(P, 1, 1).h2 - h2syn(P, 1, 1, method="riccati").h2) < 1e-3
    True
    """
    if method == "lmi":
        return h2syn_lmi(P, nmeas, ncon, solver=solver)
    if method == "riccati":
        return h2syn_riccati(P, nmeas, ncon)
    raise ValueError(f"method: expected 'lmi' or 'riccati'; got {method!r}")
