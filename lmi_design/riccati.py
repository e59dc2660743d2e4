"""Glover–Doyle H∞ synthesis by γ-iteration on two Hamiltonians (the Riccati reference).

Zhou, Doyle & Glover, *Robust and Optimal Control* (1996), Thm 16.4 and §17.1, for
``D11 = 0`` with ``D12ᵀD12 = I``, ``D21D21ᵀ = I`` (reached by scaling ``u`` and ``y``) and cross
terms allowed: a controller with ``‖lft(P, K)‖∞ < γ`` exists iff the stabilising solutions

.. math::

    X_∞ = \\mathrm{Ric}\\begin{bmatrix} A - B_2D_{12}^TC_1 & γ^{-2}B_1B_1^T - B_2B_2^T \\\\
    -C_1^T(I - D_{12}D_{12}^T)C_1 & -(A - B_2D_{12}^TC_1)^T \\end{bmatrix},\\quad
    Y_∞ = \\mathrm{Ric}\\begin{bmatrix} (A - B_1D_{21}^TC_2)^T & γ^{-2}C_1^TC_1 - C_2^TC_2 \\\\
    -B_1(I - D_{21}^TD_{21})B_1^T & -(A - B_1D_{21}^TC_2) \\end{bmatrix}

exist, are positive semidefinite and ``ρ(X∞Y∞) < γ²``.  The central controller (``u = K y``) is
``K = [[Â, −Z L], [F, 0]]`` with ``F = −(B2ᵀX∞ + D12ᵀC1)``, ``L = −(Y∞C2ᵀ + B1D21ᵀ)``,
``Z = (I − γ⁻²Y∞X∞)⁻¹``, ``Â = A + γ⁻²B1B1ᵀX∞ + B2F + ZL(C2 + γ⁻²D21B1ᵀX∞)``.
Ric is computed from the ordered real Schur form (stable invariant subspace).
Continuous time; ``D11 ≠ 0`` is not handled (the LMI path is) and raises
:class:`AssumptionViolation`.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import control
import numpy as np
import scipy.linalg

from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, certify_hinf
from lmi_design.errors import AssumptionViolation, CertificateFailed, InfeasibleLMI
from lmi_design.partition import PlantPartition, partition
from lmi_design.result import Diagnostics, HinfResult, SynthesisStatus

_log = logging.getLogger(__name__)

_BISECTION_RTOL = 1e-9
_PSD_TOL = 1e-9
_AXIS_TOL = 1e-9


def stabilizing_solution(H: np.ndarray) -> np.ndarray | None:
    """``X = Ric(H)`` from the stable invariant subspace of the Hamiltonian ``H`` (2n × 2n).

    Returns ``None`` when ``H`` has eigenvalues on the imaginary axis or the subspace is not a
    graph (``U11`` singular).
    """
    n = H.shape[0] // 2
    try:
        _, U, sdim = scipy.linalg.schur(H, sort="lhp")
    except np.linalg.LinAlgError:
        # Eigenvalues too close to the axis to be ordered reliably: no stabilising solution.
        return None
    scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(H)))))
    if sdim != n or np.min(np.abs(np.linalg.eigvals(H).real)) < _AXIS_TOL * scale:
        return None
    U11, U21 = U[:n, :n], U[n:, :n]
    if np.linalg.cond(U11) > 1e12:
        return None
    X = np.linalg.solve(U11.T, U21.T).T
    return (X + X.T) / 2


@dataclasses.dataclass(frozen=True)
class _Normalised:
    b: PlantPartition
    R_u: np.ndarray
    R_y: np.ndarray


def _normalise(b: PlantPartition) -> _Normalised:
    violations = riccati_violations(b)
    if violations:
        raise AssumptionViolation(violations[0], "; ".join(violations))
    if np.any(b.D11):
        raise AssumptionViolation("D11 = 0", f"max |D11| = {np.max(np.abs(b.D11)):.3g}")
    if b.is_discrete:
        raise AssumptionViolation("continuous time", f"dt = {b.dt}")
    R_u = scipy.linalg.fractional_matrix_power(b.D12.T @ b.D12, -0.5).real
    R_y = scipy.linalg.fractional_matrix_power(b.D21 @ b.D21.T, -0.5).real
    nb = dataclasses.replace(b, B2=b.B2 @ R_u, D12=b.D12 @ R_u, C2=R_y @ b.C2, D21=R_y @ b.D21)
    return _Normalised(nb, R_u, R_y)


def _riccati_pair(b: PlantPartition, gamma: float) -> tuple[np.ndarray, np.ndarray] | None:
    g2 = gamma**-2
    A, B1, B2, C1, C2, D12, D21 = b.A, b.B1, b.B2, b.C1, b.C2, b.D12, b.D21
    Ax = A - B2 @ D12.T @ C1
    Hx = np.block(
        [
            [Ax, g2 * B1 @ B1.T - B2 @ B2.T],
            [-C1.T @ (np.eye(b.p1) - D12 @ D12.T) @ C1, -Ax.T],
        ]
    )
    Ay = A - B1 @ D21.T @ C2
    Hy = np.block(
        [
            [Ay.T, g2 * C1.T @ C1 - C2.T @ C2],
            [-B1 @ (np.eye(b.m1) - D21.T @ D21) @ B1.T, -Ay],
        ]
    )
    X = stabilizing_solution(Hx)
    Y = stabilizing_solution(Hy)
    if X is None or Y is None:
        return None
    return X, Y


def _feasible(b: PlantPartition, gamma: float) -> bool:
    pair = _riccati_pair(b, gamma)
    if pair is None:
        return False
    X, Y = pair
    tol = _PSD_TOL * max(1.0, np.abs(X).max(), np.abs(Y).max())
    if np.linalg.eigvalsh(X).min() < -tol or np.linalg.eigvalsh(Y).min() < -tol:
        return False
    return bool(np.max(np.abs(np.linalg.eigvals(X @ Y))) < gamma**2)


def optimal_level(b: PlantPartition) -> float:
    """Smallest feasible γ of the normalised plant ``b`` by bisection (relative tolerance 1e-9)."""
    hi = 1.0
    for _ in range(200):
        if _feasible(b, hi):
            break
        hi *= 2.0
    else:
        raise InfeasibleLMI(None, "no feasible level below 2^200", "riccati")
    lo = 0.0
    while hi - lo > _BISECTION_RTOL * hi:
        mid = (lo + hi) / 2.0
        if _feasible(b, mid):
            hi = mid
        else:
            lo = mid
    return hi


def central_controller(
    b: PlantPartition, gamma: float
) -> tuple[control.StateSpace, float, np.ndarray, np.ndarray]:
    """Central controller at level ``gamma`` of the normalised plant, with ``cond(I − γ⁻²YX)``."""
    pair = _riccati_pair(b, gamma)
    if pair is None:
        raise InfeasibleLMI(gamma, "Hamiltonian has imaginary-axis eigenvalues", "riccati")
    X, Y = pair
    g2 = gamma**-2
    F = -(b.B2.T @ X + b.D12.T @ b.C1)
    L = -(Y @ b.C2.T + b.B1 @ b.D21.T)
    W = np.eye(b.n) - g2 * Y @ X
    Z = np.linalg.inv(W)
    Ah = b.A + g2 * b.B1 @ b.B1.T @ X + b.B2 @ F + Z @ L @ (b.C2 + g2 * b.D21 @ b.B1.T @ X)
    K = control.ss(Ah, -Z @ L, F, np.zeros((b.m2, b.p2)))
    return K, float(np.linalg.cond(W)), X, Y


def hinfsyn_riccati(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    gamma: float | None = None,
    backoff: float = 1e-6,
    max_retries: int = 8,
) -> HinfResult:
    """Glover–Doyle H∞ synthesis; use :func:`lmi_design.hinfsyn` with ``method="riccati"``.

    The optimal level is found by bisection; the central controller is built at
    ``γ_opt·(1 + δ)`` and certified on ``P``, ``δ`` widened ×10 on failure.

    Raises
    ------
    AssumptionViolation
        D12/D21 rank, imaginary-axis zeros, ``D11 ≠ 0`` or a discrete plant.
    NotStabilizable, PartitionError, NonFiniteData
        Bad plant.
    InfeasibleLMI
        The requested ``gamma`` is below the optimum.
    CertificateFailed
        No certified controller.
    """
    start = time.perf_counter()
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    if np.any(b.D22):
        raise AssumptionViolation("D22 = 0", "loop-shift D22 first or use method='lmi'")
    norm = _normalise(b)
    nb = norm.b
    if gamma is None:
        level = optimal_level(nb)
        deltas = [backoff * 10.0**k for k in range(max_retries + 1)]
    else:
        if not _feasible(nb, float(gamma)):
            raise InfeasibleLMI(float(gamma), "γ-test failed", "riccati")
        level, deltas = float(gamma), [0.0]
    last = np.inf
    for attempt, delta in enumerate(deltas):
        target = level * (1.0 + delta)
        try:
            Kn, cond, X, Y = central_controller(nb, target)
        except InfeasibleLMI:
            continue
        K = control.ss(Kn.A, Kn.B @ norm.R_y, norm.R_u @ Kn.C, norm.R_u @ Kn.D @ norm.R_y)
        cert = certify_hinf(P, K, target)
        last = cert.norm
        if not cert.passed:
            continue
        return HinfResult(
            K=K,
            gamma=float(cert.norm),
            gamma_lmi=level,
            closed_loop=cert.closed_loop,
            status=SynthesisStatus.OPTIMAL if gamma is None else SynthesisStatus.SUBOPTIMAL,
            method="riccati",
            X=X,
            Y=Y,
            solver="scipy",
            build_time_s=0.0,
            solve_time_s=time.perf_counter() - start,
            diagnostics=Diagnostics(
                backoff=delta,
                certification_retries=attempt,
                cond_rebuild=cond,
                coupling_margin=float("nan"),
                solver_status="riccati",
                assumptions_violated=(),
            ),
        )
    raise CertificateFailed(level * (1.0 + deltas[-1]) * (1 + CERTIFICATE_RTOL), last, len(deltas))
