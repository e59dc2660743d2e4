"""Plant scaling before an LMI solve: diagonal state balancing and performance normalisation.

State balancing (a diagonal similarity ``x = T x̃``, powers of two so it is exact in floating
point) equalises the row and column norms of ``[[A, B], [C, 0]]`` over the states, as MATLAB's
``ssbal`` does: the LMI variables then have comparable entries and the solver's absolute
tolerances mean the same thing for every state.  The controller ``u = K y`` is unchanged by a
state similarity of the plant.  Performance normalisation divides ``z`` by the expected level so
that the LMI level is of order one (the strictness margin is absolute, see
:mod:`lmi_design.solvers`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lmi_design.partition import PlantPartition


def balancing_scaling(b: PlantPartition, *, sweeps: int = 20) -> np.ndarray:
    """Diagonal ``T`` (as a vector ``t``, powers of 2) balancing ``[[A, B], [C, 0]]``.

    Osborne iteration on the state rows/columns: each state ``i`` is rescaled by
    ``√(‖col_i‖/‖row_i‖)`` (rounded to a power of 2), off-diagonal parts only.

    Returns
    -------
    ndarray, shape (n,)
        ``t`` with ``x = diag(t) x̃``.
    """
    B = np.hstack([b.B1, b.B2])
    C = np.vstack([b.C1, b.C2])
    n = b.n
    t = np.ones(n)
    for _ in range(sweeps):
        changed = False
        for i in range(n):
            A_s = b.A * t[None, :] / t[:, None]
            row = np.hypot(np.linalg.norm(np.delete(A_s[i], i)), np.linalg.norm(B[i] / t[i]))
            col = np.hypot(np.linalg.norm(np.delete(A_s[:, i], i)), np.linalg.norm(C[:, i] * t[i]))
            if row == 0.0 or col == 0.0:
                continue
            f = 2.0 ** np.round(0.5 * np.log2(row / col))
            if f != 1.0:
                t[i] *= f
                changed = True
        if not changed:
            break
    return t


def scale_states(b: PlantPartition, t: np.ndarray) -> PlantPartition:
    """The plant in ``x̃ = diag(t)⁻¹ x``: ``Ã = T⁻¹AT``, ``B̃ = T⁻¹B``, ``C̃ = CT``."""
    Tinv = 1.0 / t
    return dataclasses.replace(
        b,
        A=b.A * t[None, :] * Tinv[:, None],
        B1=b.B1 * Tinv[:, None],
        B2=b.B2 * Tinv[:, None],
        C1=b.C1 * t[None, :],
        C2=b.C2 * t[None, :],
    )


def scale_performance(b: PlantPartition, level: float) -> PlantPartition:
    """Divide the performance output ``z`` by ``level`` (so a level ``γ`` becomes ``γ/level``)."""
    if not (np.isfinite(level) and level > 0):
        raise ValueError(f"level: expected a finite positive number; got {level!r}")
    return dataclasses.replace(b, C1=b.C1 / level, D11=b.D11 / level, D12=b.D12 / level)


def transform_states(b: PlantPartition, T: np.ndarray) -> PlantPartition:
    """The plant in ``x̃ = T⁻¹ x`` for a general invertible ``T``: ``(T⁻¹AT, T⁻¹B, CT)``."""
    Tinv = np.linalg.inv(T)
    return dataclasses.replace(
        b, A=Tinv @ b.A @ T, B1=Tinv @ b.B1, B2=Tinv @ b.B2, C1=b.C1 @ T, C2=b.C2 @ T
    )


def pair_balancing(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``T`` with ``T⁻¹ X T⁻ᵀ = Tᵀ Y T = Σ`` (diagonal), for SPD ``X, Y``; and ``diag Σ``.

    The similarity that makes the two LMI variables equal and diagonal, as balanced truncation
    does for Gramians: ``X = LLᵀ``, ``LᵀYL = UΣ²Uᵀ``, ``T = LUΣ^{-1/2}``.  Their eigenvalues
    become ``σ_i = √λ_i(XY)`` and the variables of a solve on the transformed plant have
    comparable sizes.
    """
    Xs = (X + X.T) / 2
    Ys = (Y + Y.T) / 2
    L = np.linalg.cholesky(Xs)
    w, U = np.linalg.eigh(L.T @ Ys @ L)
    sigma = np.sqrt(np.maximum(w, np.finfo(float).tiny))
    T = (L @ U) / np.sqrt(sigma)[None, :]
    return T, sigma


def usable_pair_balancing(
    X: np.ndarray, Y: np.ndarray, max_cond: float = 1e10
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`pair_balancing` of ``X, Y`` (n, n), or ``None`` if it is unusable.

    Unusable: ``X, Y`` not SPD, or ``T`` non-finite or with condition number above ``max_cond``.
    """
    try:
        T, sigma = pair_balancing(X, Y)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > max_cond:
        return None
    return T, sigma
