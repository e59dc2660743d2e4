"""Glover–Doyle H∞ synthesis by γ-iteration on two Hamiltonians (the Riccati reference).

Zhou, Doyle & Glover, *Robust and Optimal Control* (1996), Thm 17.1 (the general case,
``D11 ≠ 0`` allowed), on the plant normalised to ``D12 = [0; I]``, ``D21 = [0, I]`` (scaling of
``u`` and ``y``, orthogonal changes of ``z`` and ``w`` that leave every norm unchanged).  With
``B = [B1, B2]``, ``C = [C1; C2]``, ``D1• = [D11, D12]``, ``D•1 = [D11; D21]``,
``R = D1•ᵀD1• − diag(γ²I, 0)``, ``R̃ = D•1D•1ᵀ − diag(γ²I, 0)``, a controller with
``‖lft(P, K)‖∞ < γ`` exists iff ``γ > max(σ̄[D1111, D1112], σ̄[D1111ᵀ, D1121ᵀ])`` and the
stabilising solutions

.. math::

    X_∞ = \\mathrm{Ric}\\Big(\\begin{bmatrix} A & 0 \\\\ -C_1^TC_1 & -A^T \\end{bmatrix} -
    \\begin{bmatrix} B \\\\ -C_1^TD_{1•} \\end{bmatrix} R^{-1} [D_{1•}^TC_1,\\ B^T]\\Big),\\quad
    Y_∞ = \\mathrm{Ric}\\Big(\\begin{bmatrix} A^T & 0 \\\\ -B_1B_1^T & -A \\end{bmatrix} -
    \\begin{bmatrix} C^T \\\\ -B_1D_{•1}^T \\end{bmatrix} \\tilde R^{-1} [D_{•1}B_1^T,\\ C]\\Big)

exist, are positive semidefinite and ``ρ(X∞Y∞) < γ²``.  With ``F = −R⁻¹(D1•ᵀC1 + BᵀX∞)``
(rows ``[F11; F12; F2]`` split as ``w = (w1, w2)``, ``u``), ``L = −(B1D•1ᵀ + Y∞Cᵀ)R̃⁻¹``
(columns ``[L11, L12, L2]`` split as ``z = (z1, z2)``, ``y``), ``Z = (I − γ⁻²Y∞X∞)⁻¹`` and
``D̂11 = −D1121D1111ᵀ(γ²I − D1111D1111ᵀ)⁻¹D1112 − D1122``, the central controller (``u = K y``,
``Q = 0`` in the theorem's parametrisation, the factors ``D̂12``, ``D̂21`` cancelling) is

.. math::

    K = \\left[\\begin{array}{c|c} A + BF − \\hat B_1(C_2 + F_{12}) & \\hat B_1 \\\\ \\hline
    F_2 − \\hat D_{11}(C_2 + F_{12}) & \\hat D_{11} \\end{array}\\right],\\quad
    \\hat B_1 = −Z L_2 + Z(B_2 + L_{12})\\hat D_{11} .

For ``D11 = 0`` this is Thm 16.4's ``K = [[A + γ⁻²B1B1ᵀX∞ + B2F + ZL(C2 + γ⁻²D21B1ᵀX∞), −ZL],
[F, 0]]``.  Ric is computed from the ordered real Schur form (stable invariant subspace).
``D22 ≠ 0`` is handled by a loop shift (design for ``D22 = 0``, then ``K = K̃(I + D22K̃)⁻¹``).

Discrete plants are mapped to continuous time by the bilinear transform of
:mod:`lmi_design.bilinear` (H∞ norms and interconnections are preserved; the image has
``D11 ≠ 0`` in general), solved there, and the controller is mapped back and certified on the
discrete plant.  Continuous plants with ``D11 ≠ 0`` go through the same general formulas.
"""

from __future__ import annotations

import dataclasses
import logging
import re
import time
from collections.abc import Callable

import control
import numpy as np
import scipy.linalg

from lmi_design import _algebra as alg
from lmi_design import bilinear
from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, certify_hinf
from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    InfeasibleLMI,
    RiccatiInfeasible,
)
from lmi_design.partition import PlantPartition, partition
from lmi_design.result import Diagnostics, HinfResult, SynthesisStatus

_log = logging.getLogger(__name__)

_BISECTION_RTOL = 1e-9
_PSD_TOL = 1e-9
_LEVEL_FLOOR = 1e-12
"""Absolute floor of the level bisection, relative to its first feasible upper bound (≥ 1)."""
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
    """The plant with ``D12 = [0; I]``, ``D21 = [0, I]``; ``u = R_u u'``, ``y' = R_y y``."""

    b: PlantPartition
    R_u: np.ndarray
    R_y: np.ndarray


def _normalise(b: PlantPartition) -> _Normalised:
    """Scale ``u``, ``y`` and rotate ``z``, ``w`` (orthogonally) to the normalised plant.

    ``D12 R_u`` has orthonormal columns and ``Θ_z = [D12⊥ᵀ; (D12R_u)ᵀ]`` maps it to ``[0; I]``;
    likewise ``R_y D21`` and ``Θ_w = [D21⊥ᵀ; R_yD21]`` give ``R_y D21 Θ_wᵀ = [0, I]``.  The
    closed loop becomes ``Θ_z T Θ_wᵀ``, with the same norms.
    """
    R_u = scipy.linalg.fractional_matrix_power(b.D12.T @ b.D12, -0.5).real
    R_y = scipy.linalg.fractional_matrix_power(b.D21 @ b.D21.T, -0.5).real
    D12 = b.D12 @ R_u
    D21 = R_y @ b.D21
    theta_z = np.vstack([scipy.linalg.null_space(D12.T).T, D12.T])
    theta_w = np.vstack([scipy.linalg.null_space(D21).T, D21])
    nb = dataclasses.replace(
        b,
        B1=b.B1 @ theta_w.T,
        B2=b.B2 @ R_u,
        C1=theta_z @ b.C1,
        C2=R_y @ b.C2,
        D11=theta_z @ b.D11 @ theta_w.T,
        D12=np.vstack([np.zeros((b.p1 - b.m2, b.m2)), np.eye(b.m2)]),
        D21=np.hstack([np.zeros((b.p2, b.m1 - b.p2)), np.eye(b.p2)]),
        D22=np.zeros((b.p2, b.m2)),
    )
    return _Normalised(nb, R_u, R_y)


def _d11_blocks(b: PlantPartition) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``D1111, D1112, D1121, D1122`` of the normalised plant (rows z1 | z2, columns w1 | w2)."""
    r, c = b.p1 - b.m2, b.m1 - b.p2
    D = b.D11
    return D[:r, :c], D[:r, c:], D[r:, :c], D[r:, c:]


def level_lower_bound(b: PlantPartition) -> float:
    """``max(σ̄[D1111, D1112], σ̄[D1111ᵀ, D1121ᵀ])``: every feasible γ lies strictly above it."""
    D1111, D1112, D1121, _ = _d11_blocks(b)
    top = np.hstack([D1111, D1112])
    left = np.vstack([D1111, D1121])
    norms = [np.linalg.norm(M, 2) if M.size else 0.0 for M in (top, left)]
    return float(max(norms))


def _stacked_weights(b: PlantPartition, gamma: float) -> tuple[np.ndarray, ...]:
    """The stacked blocks and indefinite weights of both Riccati equations at level ``gamma``.

    Returns ``B = [B1 B2]`` (n, m1+m2), ``C = [C1; C2]`` (p1+p2, n), ``D1 = [D11 D12]``
    (p1, m1+m2), ``Dc = [D11; D21]`` (p1+p2, m1), ``R = D1ᵀD1 − diag(γ²I_m1, 0)`` and
    ``R̃ = DcDcᵀ − diag(γ²I_p1, 0)`` (fresh arrays).
    """
    m1, p1 = b.m1, b.p1
    g2 = gamma**2
    B = np.hstack([b.B1, b.B2])
    C = np.vstack([b.C1, b.C2])
    D1 = np.hstack([b.D11, b.D12])
    Dc = np.vstack([b.D11, b.D21])
    R = D1.T @ D1
    R[:m1, :m1] -= g2 * np.eye(m1)
    Rt = Dc @ Dc.T
    Rt[:p1, :p1] -= g2 * np.eye(p1)
    return B, C, D1, Dc, R, Rt


def _riccati_pair(b: PlantPartition, gamma: float) -> tuple[np.ndarray, np.ndarray] | str:
    """``(X∞, Y∞)`` at ``gamma``, or why they do not exist (the failing condition, in words)."""
    bound = level_lower_bound(b)
    if not gamma > bound:
        return f"gamma is not above the D11 bound {bound:.6g}"
    n = b.n
    B, C, D1, Dc, R, Rt = _stacked_weights(b, gamma)
    Z = np.zeros((n, n))
    overflow = f"the Hamiltonians overflow at gamma = {gamma:.3g} (gamma too small to test)"
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            Hx = np.block([[b.A, Z], [-b.C1.T @ b.C1, -b.A.T]]) - np.vstack(
                [B, -b.C1.T @ D1]
            ) @ np.linalg.solve(R, np.hstack([D1.T @ b.C1, B.T]))
            Hy = np.block([[b.A.T, Z], [-b.B1 @ b.B1.T, -b.A]]) - np.vstack(
                [C.T, -b.B1 @ Dc.T]
            ) @ np.linalg.solve(Rt.T, np.hstack([Dc @ b.B1.T, C]))
    except np.linalg.LinAlgError:  # γ² = 0 in floating point: R singular
        return overflow
    if not (np.all(np.isfinite(Hx)) and np.all(np.isfinite(Hy))):
        # γ² so small that R⁻¹ overflows: nothing can be decided in double precision.
        return overflow
    X = stabilizing_solution(Hx)
    if X is None:
        return "the X∞ Hamiltonian has no stabilising solution (imaginary-axis eigenvalues)"
    Y = stabilizing_solution(Hy)
    if Y is None:
        return "the Y∞ Hamiltonian has no stabilising solution (imaginary-axis eigenvalues)"
    return X, Y


def _gamma_test(b: PlantPartition, gamma: float) -> str | None:
    """Glover–Doyle γ-test: ``None`` when ``gamma`` is achievable, else the failed condition."""
    pair = _riccati_pair(b, gamma)
    if isinstance(pair, str):
        return pair
    X, Y = pair
    tol = _PSD_TOL * max(1.0, np.abs(X).max(), np.abs(Y).max())
    for name, M in (("X∞", X), ("Y∞", Y)):
        lam = float(np.linalg.eigvalsh(M).min())
        if lam < -tol:
            return f"{name} is not positive semidefinite (λ_min = {lam:.3g})"
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))))
    if not rho < gamma**2:
        return f"ρ(X∞Y∞) = {rho:.6g} ≥ gamma² = {gamma**2:.6g}"
    return None


def _feasible(b: PlantPartition, gamma: float) -> bool:
    return _gamma_test(b, gamma) is None


def optimal_level(b: PlantPartition) -> float:
    """Smallest feasible γ of the normalised plant ``b`` by bisection.

    The bracket ``[lo, hi]`` is halved until ``hi − lo ≤ rtol·hi + atol`` with ``rtol = 1e-9``
    and ``atol = 1e-12·hi₀`` (``hi₀`` the first feasible upper bound, ≥ 1): the absolute floor
    ends the bisection on plants whose optimal level is 0 (perfect disturbance rejection),
    where ``lo`` stays 0 and a relative test alone would halve γ until γ² underflows.  Such a
    plant's level is then reported as ``hi ≤ 2e-12·hi₀`` ("level ≈ 0", logged at INFO).
    """
    lo = level_lower_bound(b)
    hi = max(1.0, 2.0 * lo)
    for _ in range(200):
        if _feasible(b, hi):
            break
        hi *= 2.0
    else:
        raise InfeasibleLMI(None, "no feasible level below 2^200", "riccati")
    atol = _LEVEL_FLOOR * hi
    while hi - lo > _BISECTION_RTOL * hi + atol:
        mid = (lo + hi) / 2.0
        if _feasible(b, mid):
            hi = mid
        else:
            lo = mid
    if hi <= 2.0 * atol:
        _log.info("Riccati level ≈ 0 reached: γ ≤ %.3g (the bisection's absolute floor)", hi)
    return hi


def central_controller(
    b: PlantPartition, gamma: float
) -> tuple[control.StateSpace, float, np.ndarray, np.ndarray]:
    """Central controller at level ``gamma`` of the normalised plant, with ``cond(I − γ⁻²YX)``."""
    pair = _riccati_pair(b, gamma)
    if isinstance(pair, str):
        raise RiccatiInfeasible(gamma, pair)
    X, Y = pair
    n, m1, p1, m2, p2 = b.n, b.m1, b.p1, b.m2, b.p2
    g2 = gamma**2
    B, C, D1, Dc, R, Rt = _stacked_weights(b, gamma)
    F = -np.linalg.solve(R, D1.T @ b.C1 + B.T @ X)
    L = -np.linalg.solve(Rt.T, (b.B1 @ Dc.T + Y @ C.T).T).T
    F12, F2 = F[m1 - p2 : m1], F[m1:]
    L12, L2 = L[:, p1 - m2 : p1], L[:, p1:]
    D1111, D1112, D1121, D1122 = _d11_blocks(b)
    r = D1111.shape[0]
    Dh11 = -D1121 @ D1111.T @ np.linalg.solve(g2 * np.eye(r) - D1111 @ D1111.T, D1112) - D1122
    W = np.eye(n) - Y @ X / g2
    Z = np.linalg.inv(W)
    Bh1 = -Z @ L2 + Z @ (b.B2 + L12) @ Dh11
    Ch1 = F2 - Dh11 @ (b.C2 + F12)
    Ah = b.A + B @ F - Bh1 @ (b.C2 + F12)
    K = control.ss(Ah, Bh1, Ch1, Dh11)
    return K, float(np.linalg.cond(W)), X, Y


def _violation(violations: list[str], where: str = "") -> AssumptionViolation:
    """The error for ``riccati_violations`` output, each fact said once.

    A violation reads ``"name (rank r < n)"`` or just ``"name"``: the first one's name is the
    assumption; its numbers and the other violations are the detail.
    """
    match = re.fullmatch(r"(.*) \((rank .*)\)", violations[0])
    name, numbers = (match.group(1), match.group(2)) if match else (violations[0], "")
    parts = [numbers] if numbers else []
    parts += [f"also violated: {v}" for v in violations[1:]]
    return AssumptionViolation(name + where, "; ".join(parts) or "required by the Riccati formulas")


def _design_plant(
    b: PlantPartition,
) -> tuple[PlantPartition, Callable[[control.StateSpace], control.StateSpace]]:
    """The continuous plant the γ-iteration runs on, and the map of its controllers back."""
    if not b.is_discrete:
        violations = riccati_violations(b)
        if violations:
            raise _violation(violations)
        return b, lambda K: K
    P = b.to_statespace()
    A, B, C, D = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C, P.D))
    Ac, Bc, Cc, Dc = bilinear.to_continuous(A, B, C, D, b.dt)
    m1, p1 = b.m1, b.p1
    bc = PlantPartition(
        Ac, Bc[:, :m1], Bc[:, m1:], Cc[:p1], Cc[p1:],
        Dc[:p1, :m1], Dc[:p1, m1:], Dc[p1:, :m1], Dc[p1:, m1:], 0.0,
    )  # fmt: skip
    violations = riccati_violations(bc)
    if violations:
        raise _violation(violations, " of the bilinear image (P(z = -1) plays the part of D)")
    return bc, lambda K: bilinear.statespace_to_discrete(K, b.dt)


def _optimal_level_or_none(b: PlantPartition) -> float | None:
    """The optimal level for an error message; ``None`` when the bisection itself fails."""
    try:
        return optimal_level(b)
    except InfeasibleLMI:
        return None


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
    ``γ_opt·(1 + δ)`` and certified on ``P`` (discrete ``P``: in discrete time, after mapping the
    controller back), ``δ`` widened ×10 on failure.  The result's ``X``, ``Y`` are ``X∞``,
    ``Y∞`` of the normalised plant (discrete ``P``: of its normalised bilinear image).

    Raises
    ------
    AssumptionViolation
        D12/D21 rank, imaginary-axis (discrete: unit-circle) zeros, a discrete plant pole at
        ``z = −1``.  (``D11 ≠ 0`` is accepted in continuous and discrete time.)
    NotStabilizable, PartitionError, NonFiniteData
        Bad plant.
    RiccatiInfeasible
        (an :class:`InfeasibleLMI`) The requested ``gamma`` is at or below the optimum: the
        failed γ-test condition and the optimal level are in the message.
    CertificateFailed
        No certified controller.
    """
    start = time.perf_counter()
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    design, to_plant = _design_plant(b)
    norm = _normalise(design)
    nb = norm.b
    if gamma is None:
        level = optimal_level(nb)
        deltas = [backoff * 10.0**k for k in range(max_retries + 1)]
    else:
        failed = _gamma_test(nb, float(gamma))
        if failed is not None:
            raise RiccatiInfeasible(float(gamma), failed, _optimal_level_or_none(nb))
        level, deltas = float(gamma), [0.0]
    last = np.inf
    for attempt, delta in enumerate(deltas):
        target = level * (1.0 + delta)
        try:
            Kn, cond, X, Y = central_controller(nb, target)
        except InfeasibleLMI:
            continue
        Kc = control.ss(Kn.A, Kn.B @ norm.R_y, norm.R_u @ Kn.C, norm.R_u @ Kn.D @ norm.R_y)
        try:
            K = to_plant(alg.loop_shift(Kc, design.D22))
        except AssumptionViolation as exc:
            _log.info("δ = %.1e: controller not mappable back: %s", delta, exc)
            continue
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
