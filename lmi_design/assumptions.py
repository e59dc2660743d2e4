"""Standing assumptions of the H∞/H2 problem, checked by PBH rank tests.

- existence of any stabilising controller: ``(A, B2)`` stabilisable, ``(C2, A)`` detectable;
- Riccati (Glover–Doyle) regularity: ``D12`` full column rank, ``D21`` full row rank,
  ``[[A − jωI, B2], [C1, D12]]`` full column rank and ``[[A − jωI, B1], [C2, D21]]`` full row
  rank for every ω (no imaginary-axis zeros; for discrete plants the unit circle).
"""

from __future__ import annotations

import numpy as np

from lmi_design.errors import NotStabilizable
from lmi_design.partition import PlantPartition

_RANK_RTOL = 1e-9
_AXIS_TOL = 1e-8


def _rank(M: np.ndarray) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > _RANK_RTOL * max(1.0, float(s[0]))))


def _unstable(eig: complex, discrete: bool, tol: float) -> bool:
    return abs(eig) >= 1.0 - tol if discrete else eig.real >= -tol


def _on_boundary(eig: complex, discrete: bool) -> bool:
    scale = max(1.0, abs(eig))
    return abs(abs(eig) - 1.0) < _AXIS_TOL if discrete else abs(eig.real) < _AXIS_TOL * scale


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, *, discrete: bool) -> list[complex]:
    """Eigenvalues of ``A`` outside the open stability region failing ``rank[A − λI, B] = n``."""
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if _unstable(lam, discrete, 1e-10) and _rank(np.hstack([A - lam * np.eye(n), B])) < n:
            bad.append(complex(lam))
    return bad


def check_stabilizable(b: PlantPartition) -> None:
    """Raise :class:`NotStabilizable` unless ``(A, B2)`` is stabilisable and ``(C2, A)`` detectable."""
    modes = uncontrollable_modes(b.A, b.B2, discrete=b.is_discrete)
    if modes:
        raise NotStabilizable("(A, B2)", modes)
    modes = uncontrollable_modes(b.A.T, b.C2.T, discrete=b.is_discrete)
    if modes:
        raise NotStabilizable("(C2, A)", modes)


def _axis_zeros(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, discrete: bool
) -> list[complex]:
    """Boundary zeros of ``[[A − λI, B], [C, D]]`` for ``D`` of full column rank.

    With ``D⁺`` the pseudo-inverse and ``D⊥`` an orthonormal basis of ``ker Dᵀ``, the zeros are
    the eigenvalues of ``Ã = A − B D⁺ C`` unobservable from ``D⊥ᵀ C``.
    """
    Dp = np.linalg.pinv(D)
    At = A - B @ Dp @ C
    u = np.linalg.svd(D)[0]
    Dperp = u[:, _rank(D) :]
    Ct = Dperp.T @ C
    n = A.shape[0]
    zeros = []
    for lam in np.linalg.eigvals(At):
        if _on_boundary(lam, discrete) and _rank(np.vstack([At - lam * np.eye(n), Ct])) < n:
            zeros.append(complex(lam))
    return zeros


def riccati_violations(b: PlantPartition) -> list[str]:
    """Names of the Riccati regularity assumptions that fail (empty list: regular problem)."""
    bad = []
    if _rank(b.D12) < b.m2:
        bad.append(f"D12 full column rank (rank {_rank(b.D12)} < {b.m2})")
    elif _axis_zeros(b.A, b.B2, b.C1, b.D12, b.is_discrete):
        bad.append("no imaginary-axis zeros of (A, B2, C1, D12)")
    if _rank(b.D21) < b.p2:
        bad.append(f"D21 full row rank (rank {_rank(b.D21)} < {b.p2})")
    elif _axis_zeros(b.A.T, b.C2.T, b.B1.T, b.D21.T, b.is_discrete):
        bad.append("no imaginary-axis zeros of (A, B1, C2, D21)")
    return bad
