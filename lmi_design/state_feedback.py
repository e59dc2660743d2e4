"""State-feedback H∞ and mixed H2/H∞ synthesis with regional pole placement (LMIs).

With ``u = K x``, ``K = W X⁻¹`` and ``X ≻ 0`` (Scherer, Gahinet & Chilali, IEEE TAC 1997, §III):

- H∞ (continuous): ``[[AX + XAᵀ + B₂W + WᵀB₂ᵀ, B₁, (C₁X + D₁₂W)ᵀ], [B₁ᵀ, −γI, D₁₁ᵀ],
  [C₁X + D₁₂W, D₁₁, −γI]] ≺ 0``; discrete: ``[[X, AX + B₂W, B₁, 0], [·, X, 0, (C₁X + D₁₂W)ᵀ],
  [·, ·, γI, D₁₁ᵀ], [·, ·, ·, γI]] ≻ 0``.
- H2 (continuous, ``D₂₁ = 0`` for the H2 channel): ``AX + XAᵀ + B₂W + WᵀB₂ᵀ + B₁B₁ᵀ ≺ 0`` and
  ``[[Z, C₂X + D₂W], [·, X]] ≻ 0``, ``‖T₂‖₂² < trace Z``.
- Regions: :meth:`LMIRegion.lmi` on ``AX + B₂W``.

The mixed problem uses one ``X`` for every constraint (the SGC relaxation): the H2 value is an
upper bound on the true ``‖T₂‖₂``, which is recomputed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.assumptions import uncontrollable_modes
from lmi_design.certify import CERTIFICATE_RTOL
from lmi_design.errors import (
    CertificateFailed,
    NotStabilizable,
    PartitionError,
    solve_failure,
)
from lmi_design.norms import h2norm, hinfnorm
from lmi_design.partition import PlantPartition, sample_time
from lmi_design.regions import LMIRegion
from lmi_design.result import SynthesisStatus
from lmi_design.solvers import STRICTNESS, solve


@dataclass(frozen=True)
class StateFeedbackResult:
    """A certified static state feedback ``u = K x``.

    Attributes
    ----------
    K : ndarray, shape (m2, n)
    gamma : float
        Recomputed ``‖T∞‖∞`` of the H∞ channel (``nan`` when there is none).
    h2 : float
        Recomputed ``‖T₂‖₂`` of the H2 channel (``nan`` when there is none).
    h2_bound : float
        ``sqrt(trace Z)``: the LMI's upper bound on ``h2`` (``nan`` without H2 channel).
    gamma_lmi : float
        Level reached by the LMI (optimal, or the requested bound).
    poles : ndarray
        Closed-loop eigenvalues ``eig(A + B₂K)``.
    status : SynthesisStatus
    solver : str
    build_time_s, solve_time_s : float
    """

    K: np.ndarray
    gamma: float
    h2: float
    h2_bound: float
    gamma_lmi: float
    poles: np.ndarray
    status: SynthesisStatus
    solver: str
    build_time_s: float
    solve_time_s: float


def _split(P: control.StateSpace, ncon: int, name: str) -> PlantPartition:
    """Blocks of a state-feedback plant ``(w, u) → z`` (no measurement outputs)."""
    if not isinstance(P, control.StateSpace):
        raise PartitionError(name, "a control.StateSpace with inputs (w, u)", type(P).__name__)
    if not 1 <= ncon < P.ninputs:
        raise PartitionError("ncon", f"1 ≤ ncon < {P.ninputs}", ncon)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    for label, M in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise PartitionError(f"{name}.{label}", "finite entries", "NaN or inf")
    m1 = P.ninputs - ncon
    n = A.shape[0]
    return PlantPartition(
        A, B[:, :m1], B[:, m1:], C, np.zeros((0, n)), D[:, :m1], D[:, m1:],
        np.zeros((0, m1)), np.zeros((0, ncon)), sample_time(P),
    )  # fmt: skip


def _hinf_lmi(b: PlantPartition, X, W, gamma):  # type: ignore[no-untyped-def]
    AX = b.A @ X + b.B2 @ W
    CX = b.C1 @ X + b.D12 @ W
    n, m1, p1 = b.n, b.m1, b.p1
    if not b.is_discrete:
        M = alg.bmat(
            [[AX + AX.T, b.B1, CX.T], [b.B1.T, -gamma * np.eye(m1), b.D11.T],
             [CX, b.D11, -gamma * np.eye(p1)]]
        )  # fmt: skip
        return alg.sym(M)
    Z = np.zeros
    M = alg.bmat(
        [
            [X, AX, b.B1, Z((n, p1))],
            [AX.T, X, Z((n, m1)), CX.T],
            [b.B1.T, Z((m1, n)), gamma * np.eye(m1), b.D11.T],
            [Z((p1, n)), CX, b.D11, gamma * np.eye(p1)],
        ]
    )
    return -alg.sym(M)


def mixed_state_feedback(
    ncon: int,
    *,
    hinf_plant: control.StateSpace | None = None,
    h2_plant: control.StateSpace | None = None,
    gamma: float | None = None,
    regions: tuple[LMIRegion, ...] = (),
    solver: str = "CLARABEL",
) -> StateFeedbackResult:
    """Mixed H2/H∞ state feedback with pole placement (continuous; H∞-only also discrete).

    Minimises the H2 bound of ``h2_plant`` subject to ``‖T∞‖∞ < gamma`` on ``hinf_plant`` and
    closed-loop poles in every region; with only ``hinf_plant``, minimises ``γ``.

    Parameters
    ----------
    ncon : int
        Number of controls (the last inputs of each plant).
    hinf_plant, h2_plant : control.StateSpace, optional
        State-feedback plants ``(w, u) → z`` sharing ``A`` and ``B₂`` (all states measured).
    gamma : float, optional
        H∞ bound on ``hinf_plant`` when an H2 objective is given (required then).
    regions : tuple of LMIRegion
        Pole-placement regions (continuous plants).
    solver : str

    Raises
    ------
    CertificateFailed
        The recomputed closed loop is unstable or misses the LMI's H∞ level or H2 bound.
    PartitionError
        No plant, mismatched ``A``/``B₂``, or missing ``gamma`` for the mixed problem.
    NotStabilizable
        ``(A, B₂)`` not stabilisable.
    InfeasibleLMI
        The constraints cannot be met together (the backend's infeasibility verdict).
    SolverFailed
        The backend failed without a verdict.
    """
    if hinf_plant is None and h2_plant is None:
        raise PartitionError("hinf_plant/h2_plant", "at least one plant", None)
    bi = _split(hinf_plant, ncon, "hinf_plant") if hinf_plant is not None else None
    b2 = _split(h2_plant, ncon, "h2_plant") if h2_plant is not None else None
    ref = bi if bi is not None else b2
    assert ref is not None
    if bi is not None and b2 is not None:
        if not (np.array_equal(bi.A, b2.A) and np.array_equal(bi.B2, b2.B2)):
            raise PartitionError("h2_plant", "the same A and B2 as hinf_plant", "different")
        if gamma is None:
            raise PartitionError("gamma", "an H∞ bound for the mixed problem", None)
    if b2 is not None and b2.is_discrete:
        raise PartitionError("h2_plant", "a continuous plant", f"dt = {b2.dt}")
    if regions and ref.is_discrete:
        raise PartitionError("regions", "a continuous plant", f"dt = {ref.dt}")
    modes = uncontrollable_modes(ref.A, ref.B2, discrete=ref.is_discrete)
    if modes:
        raise NotStabilizable("(A, B2)", modes)

    n, m2 = ref.n, ref.m2
    X = cp.Variable((n, n), symmetric=True, name="X")
    W = cp.Variable((m2, n), name="W")
    eps = STRICTNESS
    cons = [X >> eps * np.eye(n)]
    objective_terms = []
    g_var = None
    if bi is not None:
        if gamma is None:
            g_var = cp.Variable(nonneg=True, name="gamma")
            level: cp.Variable | float = g_var
            objective_terms.append(g_var)
        else:
            level = float(gamma)
        F = _hinf_lmi(bi, X, W, level)
        cons.append(F << -eps * np.eye(F.shape[0]))
    Z = None
    if b2 is not None:
        if np.any(b2.D11):
            raise PartitionError("h2_plant.D", "D11 = 0 (finite H2 norm)", "non-zero")
        Z = cp.Variable((b2.p1, b2.p1), symmetric=True, name="Z")
        AX = b2.A @ X + b2.B2 @ W
        CX = b2.C1 @ X + b2.D12 @ W
        cons.append(alg.sym(AX + AX.T + b2.B1 @ b2.B1.T) << -eps * np.eye(n))
        cons.append(alg.sym(cp.bmat([[Z, CX], [CX.T, X]])) >> eps * np.eye(b2.p1 + n))
        objective_terms = [cp.trace(Z)]
    for region in regions:
        R = region.lmi(X, ref.A @ X + ref.B2 @ W)
        cons.append(R << -eps * np.eye(R.shape[0]))
    t0 = time.perf_counter()
    problem = cp.Problem(cp.Minimize(sum(objective_terms)), cons)
    report = solve(problem, solver)
    build_s = max(time.perf_counter() - t0 - report.solve_time_s, 0.0)
    if not report.status.has_solution:
        raise solve_failure(gamma, report.raw_status, solver, "state-feedback LMI solve")
    K = np.linalg.solve(alg.value(X).T, alg.value(W).T).T
    Acl = ref.A + ref.B2 @ K
    dt = ref.dt
    gamma_cert = np.nan
    if bi is not None:
        T = control.ss(Acl, bi.B1, bi.C1 + bi.D12 @ K, bi.D11, dt)
        gamma_cert = hinfnorm(T).norm
    h2_cert = h2_bound = np.nan
    if b2 is not None and Z is not None:
        h2_cert = h2norm(control.ss(Acl, b2.B1, b2.C1 + b2.D12 @ K, b2.D11, dt))
        h2_bound = float(np.sqrt(max(np.trace(alg.value(Z)), 0.0)))
    gamma_lmi = float(alg.value(g_var)) if g_var is not None else float(gamma or np.nan)
    _certify(Acl, dt, gamma_cert, gamma_lmi, h2_cert, h2_bound)
    status = (
        SynthesisStatus.OPTIMAL_INACCURATE
        if report.status.value == "optimal_inaccurate"
        else SynthesisStatus.OPTIMAL
    )
    return StateFeedbackResult(
        K, float(gamma_cert), float(h2_cert), h2_bound, gamma_lmi, np.linalg.eigvals(Acl),
        status, solver.upper(), build_s, report.solve_time_s,
    )  # fmt: skip


def _certify(
    Acl: np.ndarray, dt: float, gamma: float, gamma_lmi: float, h2: float, h2_bound: float
) -> None:
    """Raise :class:`CertificateFailed` unless the recomputed norms meet the LMI's claims."""
    poles = np.linalg.eigvals(Acl)
    stable = np.max(np.abs(poles)) < 1 if dt > 0 else np.max(poles.real) < 0
    if not stable:
        raise CertificateFailed(gamma_lmi, np.inf, 1)
    if np.isfinite(gamma) and not gamma <= gamma_lmi * (1 + CERTIFICATE_RTOL):
        raise CertificateFailed(gamma_lmi, gamma, 1)
    if np.isfinite(h2) and not h2 <= h2_bound * (1 + CERTIFICATE_RTOL):
        raise CertificateFailed(h2_bound, h2, 1)


def hinfsyn_state_feedback(
    P: control.StateSpace, ncon: int, *, solver: str = "CLARABEL"
) -> StateFeedbackResult:
    """Optimal H∞ state feedback ``u = K x`` for ``P: (w, u) → z`` (continuous or discrete).

    Examples
    --------
    >>> import control
    >>> P = control.ss([[1.0]], [[1.0, 1.0]], [[1.0], [0.0]], [[0.0, 0.0], [0.0, 1.0]])
    >>> r = hinfsyn_state_feedback(P, ncon=1)
    >>> bool(r.poles.real.max() < 0) and r.gamma <= r.gamma_lmi * (1 + 1e-3)
    True
    """
    return mixed_state_feedback(ncon, hinf_plant=P, solver=solver)
