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
import time
from typing import Literal

import control
import cvxpy as cp
import numpy as np
import scipy.linalg

from lmi_design import _algebra as alg
from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, certify_h2
from lmi_design.errors import AssumptionViolation, CertificateFailed, InfeasibleLMI
from lmi_design.partition import PlantPartition, partition
from lmi_design.reconstruct import (
    LinearisedVariables,
    closed_loop_blocks,
    controller_from_variables,
)
from lmi_design.result import H2Result, SynthesisStatus
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import STRICTNESS, SolveStatus, solve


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


def _optimal_trace(bs: PlantPartition, solver: str) -> tuple[float, SolveStatus, float, float]:
    """``(ν*, status, max eig of X and Y, solve time)`` of ``min trace W`` on a scaled plant."""
    v = LinearisedVariables.create(bs.n, bs.m2, bs.p2)
    W = cp.Variable((bs.p1, bs.p1), symmetric=True, name="W")
    # The optimum is an infimum over the closure of the strict LMIs; in discrete time the
    # margin biases it (measured: ε = 1e-6 put two ZOH-sampled plants 1.5e-4 above the DARE
    # optimum, ε = 0 within 2e-5), so the closure is solved there. Continuous: the margin costs
    # < 1e-5 on SGC Example 7 and the golden value was taken with it. The rebuild, which must
    # prove something, keeps the strict margin at a backed-off level.
    eps = 0.0 if bs.is_discrete else STRICTNESS
    first = cp.Problem(cp.Minimize(cp.trace(W)), _h2_constraints(bs, v, W, strictness=eps))
    report = solve(first, solver)
    if not report.status.has_solution:
        raise InfeasibleLMI(None, report.raw_status, solver)
    size = max(np.linalg.eigvalsh(alg.value(v.X))[-1], np.linalg.eigvalsh(alg.value(v.Y))[-1])
    return float(first.value), report.status, float(size), report.solve_time_s


def h2_lmi_optimum(
    P: control.StateSpace, nmeas: int, ncon: int, *, solver: str = "CLARABEL"
) -> tuple[float, SolveStatus]:
    """Optimal H2 level ``sqrt(min trace W)`` of the LMI (no controller rebuilt) and its status."""
    b = partition(P, nmeas, ncon)
    bs = scale_states(dataclasses.replace(b, D22=np.zeros_like(b.D22)), balancing_scaling(b))
    nu, status, _, _ = _optimal_trace(bs, solver)
    return float(np.sqrt(nu)), status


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
        No controller makes ``D11 + D12 D_K D21 = 0`` (infinite H2 norm) or the solver failed.
    CertificateFailed
        No rebuilt controller passed the closed-loop check.
    """
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    t = balancing_scaling(b)
    bs = scale_states(dataclasses.replace(b, D22=np.zeros_like(b.D22)), t)
    build_s = solve_s = 0.0

    t0 = time.perf_counter()
    nu, first_status, size, report_solve_s = _optimal_trace(bs, solver)
    solve_s += report_solve_s
    build_s += time.perf_counter() - t0 - report_solve_s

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
    for attempt in range(max_retries + 1):
        delta = backoff * 4.0**attempt
        level.value = nu * (1 + delta)
        t0 = time.perf_counter()
        rep = solve(second, solver)
        build_s += max(time.perf_counter() - t0 - rep.solve_time_s, 0.0)
        solve_s += rep.solve_time_s
        if not rep.status.has_solution:
            continue
        values = v2.values()
        if not b.is_discrete:
            # 𝐃 = 0 holds to solver precision only; remove the residual exactly (least squares
            # in D̂) so the closed loop is strictly proper and its H2 norm finite.
            residual = bs.D11 + bs.D12 @ values["Dh"] @ bs.D21
            values["Dh"] = values["Dh"] - np.linalg.pinv(bs.D12) @ residual @ np.linalg.pinv(bs.D21)
        cm = controller_from_variables(bs, values)
        K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b.D22)
        cert = certify_h2(P, K, np.sqrt(nu * (1 + delta)))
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
                K, cert.norm, float(np.sqrt(nu)), cert.closed_loop, status, "lmi",
                solver.upper(), build_s, solve_s,
            )  # fmt: skip
    raise CertificateFailed(np.sqrt(nu) * (1 + CERTIFICATE_RTOL), last, max_retries + 1)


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
