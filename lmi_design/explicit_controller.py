"""H∞ controller in closed form from ``X, Y`` of the projected LMIs.

Given ``X, Y`` that satisfy the two projected (level) LMIs at level ``γ`` and the coupling
``[[X, I], [I, Y]] ≻ 0``, the linearised closed-loop LMI of :mod:`lmi_design.reconstruct`
(with ``Â`` eliminated, :func:`lmi_design.reconstruct.explicit_Ah`) splits into two LMIs that
share only ``D̂``:

.. math::

    \\begin{bmatrix} AX + XA^T + B_2\\hat C + \\hat C^T B_2^T & B_x & C_x^T \\\\
    B_x^T & -γI & D^T \\\\ C_x & D & -γI \\end{bmatrix} \\prec 0,\\quad
    B_x = B_1 + B_2\\hat D D_{21},\\ C_x = C_1 X + D_{12}\\hat C,\\
    D = D_{11} + D_{12}\\hat D D_{21},

and its dual in ``(B̂, D̂)`` with ``YA + AᵀY + B̂C_2 + C_2ᵀB̂ᵀ``.  With ``R = [[−γI, Dᵀ], [D, −γI]]
≺ 0`` (``‖D‖ < γ``) the Schur complement of the first is the quadratic matrix function

.. math::

    Φ(\\hat C) = Φ_0 + L\\hat C + \\hat C^T L^T + \\hat C^T H \\hat C,\\quad
    H = E(−R^{-1})E^T,\\ E = [0,\\ D_{12}^T],

convex (``H ≻ 0`` when ``D12`` has full column rank), so ``Ĉ = −H⁻¹Lᵀ`` is its minimiser in the
matrix order: ``Φ(Ĉ) ⪰ Φ(−H⁻¹Lᵀ)`` for every ``Ĉ``, hence the LMI holds for some ``Ĉ`` (which
the projected X-LMI guarantees, by the projection lemma) iff it holds for this one.  The
same completion of the square gives ``B̂`` on the Y side (``D21`` full row rank).  ``D̂`` does
not enter the projected LMIs; it only has to keep ``‖D11 + D12 D̂ D21‖ < γ``: the
least-squares ``D̂ = −D12⁺ D11 D21⁺`` (``0`` when ``D11 = 0``).  This is the explicit
construction of Gahinet (Automatica 32(7), 1996) in the linearised variables: no SDP in the
controller variables at all.

Regular problems only (``D12`` full column rank, ``D21`` full row rank, ``‖D‖ < γ``):
otherwise :class:`ExplicitControllerError`, as for ``X, Y`` whose coupling is not positive
definite.  The caller certifies the closed loop anyway (:func:`lmi_design.certify.certify_hinf`)
and falls back to the LMI rebuild when it does not certify.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from lmi_design.partition import PlantPartition
from lmi_design.reconstruct import (
    ControllerMatrices,
    controller_from_variables,
    explicit_Ah,
    explicit_Ah_discrete,
    hinf_matrix,
)


class ExplicitControllerError(ValueError):
    """The closed-form controller does not exist for these ``X, Y`` (see the message)."""


def _check_coupling(X: np.ndarray, Y: np.ndarray, n: int) -> None:
    for name, M in (("X", X), ("Y", Y)):
        if M.shape != (n, n) or not np.all(np.isfinite(M)):
            raise ExplicitControllerError(
                f"{name}: expected a finite ({n}, {n}) matrix; got shape {M.shape}"
            )
    P = np.block([[X, np.eye(n)], [np.eye(n), Y]])
    lam = float(np.linalg.eigvalsh((P + P.T) / 2)[0])
    if not lam > 0:
        raise ExplicitControllerError(
            "X, Y: expected the coupling [[X, I], [I, Y]] positive definite; "
            f"its smallest eigenvalue is {lam:.3e}"
        )


def _quadratic_minimiser(H: np.ndarray, what: str) -> np.ndarray:
    """``H⁻¹`` for the completion of the square, with ``H`` checked positive definite."""
    H = (H + H.T) / 2
    w = np.linalg.eigvalsh(H)
    if not (w.size and w[0] > 1e-12 * max(w[-1], 1e-300)):
        raise ExplicitControllerError(
            f"{what}: expected a positive definite quadratic term (regular problem); "
            f"eigenvalues {w[0] if w.size else None!r} .. {w[-1] if w.size else None!r}"
        )
    return np.linalg.inv(H)


def explicit_variables(
    b: PlantPartition, X: np.ndarray, Y: np.ndarray, gamma: float
) -> dict[str, np.ndarray]:
    """``X, Y, Â, B̂, Ĉ, D̂`` of the closed-form completion (module doc).

    Parameters
    ----------
    b : PlantPartition
        Plant (``D22`` ignored), ``n`` states, continuous or discrete
        (:func:`_discrete_variables`).
    X, Y : ndarray, shape (n, n)
        Solutions of the projected LMIs at ``gamma`` with a positive definite coupling.
    gamma : float
        The level (dimensionless, as ``b``'s performance channels).

    Raises
    ------
    ExplicitControllerError
        Coupling not positive definite, ``‖D11 + D12 D̂ D21‖ ≥ γ``, or a
        singular quadratic term (``D12``/``D21`` rank deficient).
    """
    if not (np.isfinite(gamma) and gamma > 0):
        raise ExplicitControllerError(f"gamma: expected a finite level > 0; got {gamma!r}")
    n, m1, p1 = b.n, b.m1, b.p1
    X = (np.asarray(X, dtype=float) + np.asarray(X, dtype=float).T) / 2
    Y = (np.asarray(Y, dtype=float) + np.asarray(Y, dtype=float).T) / 2
    _check_coupling(X, Y, n)
    Dh = -np.linalg.pinv(b.D12) @ b.D11 @ np.linalg.pinv(b.D21)
    D = b.D11 + b.D12 @ Dh @ b.D21
    norm_D = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if not norm_D < gamma:
        raise ExplicitControllerError(
            f"gamma: expected above ‖D11 + D12 D̂ D21‖ = {norm_D:.6g}; got {gamma:.6g}"
        )
    if b.is_discrete:
        return _discrete_variables(b, X, Y, Dh, gamma)
    R = np.block([[-gamma * np.eye(m1), D.T], [D, -gamma * np.eye(p1)]])
    Q = -np.linalg.inv(R)  # ≻ 0
    Q = (Q + Q.T) / 2
    m2, p2 = b.m2, b.p2
    # X side: G = [B_x, C_xᵀ] = G0 + Ĉᵀ E, E = [0, D12ᵀ].
    G0 = np.hstack([b.B1 + b.B2 @ Dh @ b.D21, X @ b.C1.T])
    E = np.hstack([np.zeros((m2, m1)), b.D12.T])
    Lt = b.B2.T + E @ Q @ G0.T  # (m2, n)
    Ch = -_quadratic_minimiser(E @ Q @ E.T, "D12") @ Lt
    # Y side: G = [Y B1 + B̂ D21, C_yᵀ] = G0 + B̂ E, E = [D21, 0].
    G0 = np.hstack([Y @ b.B1, (b.C1 + b.D12 @ Dh @ b.C2).T])
    E = np.hstack([b.D21, np.zeros((p2, p1))])
    L2 = b.C2 + E @ Q @ G0.T  # (p2, n)
    Bh = -L2.T @ _quadratic_minimiser(E @ Q @ E.T, "D21")
    values = {"X": X, "Y": Y, "Bh": Bh, "Ch": Ch, "Dh": Dh}
    values["Ah"] = explicit_Ah(b, values, gamma)
    return values


def _discrete_variables(
    b: PlantPartition, X: np.ndarray, Y: np.ndarray, Dh: np.ndarray, gamma: float
) -> dict[str, np.ndarray]:
    """Discrete time: ``Ĉ, B̂`` by completing the square in the two ``Â``-free LMIs.

    In ``M ≻ 0`` (:func:`lmi_design.reconstruct.hinf_matrix`, block rows ``a1, a2, b1, b2, w,
    z``) ``Ĉ`` enters only the column ``b1`` (rows ``a1``: ``B2Ĉ``, ``z``: ``D12Ĉ``) and ``B̂``
    only the row ``a2`` (columns ``b2``: ``B̂C2``, ``w``: ``B̂D21``).  With ``r = (a1, b2, w,
    z)`` and ``M_rr ≻ 0`` (free of ``Ĉ, B̂``), the LMI without ``a2`` holds iff
    ``X − (G + UĈ)ᵀ M_rr⁻¹ (G + UĈ) ≻ 0``, convex in ``Ĉ`` with the matrix-order minimiser
    ``Ĉ = −(UᵀRU)⁻¹UᵀRG`` (``R = M_rr⁻¹``); ``B̂`` likewise on the LMI without ``b1``.  Exact
    for the chosen ``D̂``, which (unlike in continuous time) enters ``M_rr``: the least-squares
    one is not always feasible, and the caller certifies.
    """
    n, m1, m2, p2 = b.n, b.m1, b.m2, b.p2
    zero = {"X": X, "Y": Y, "Ah": np.zeros((n, n)), "Bh": np.zeros((n, p2))}
    a1, a2, b1 = np.arange(n), np.arange(n, 2 * n), np.arange(2 * n, 3 * n)

    def blocks(Dh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M = -hinf_matrix(b, {**zero, "Ch": np.zeros((m2, n)), "Dh": Dh}, gamma)
        r = np.r_[a1, np.arange(3 * n, M.shape[0])]  # a1, b2, w, z
        return M, (M[np.ix_(r, r)] + M[np.ix_(r, r)].T) / 2

    M, M_rr = blocks(Dh)
    lam = float(np.linalg.eigvalsh(M_rr)[0])
    if not lam > 0 and m2 * p2 == 1:
        # λ_min(M_rr(d)) is concave in the scalar d (M_rr affine in it): its maximiser is the
        # most central D̂, found by a bracketed scalar search from the least-squares one.
        def neg_lam(d: float) -> float:
            return -float(np.linalg.eigvalsh(blocks(np.array([[d]]))[1])[0])

        d0 = float(Dh[0, 0])
        found = scipy.optimize.minimize_scalar(neg_lam, bracket=(d0 - 1.0, d0 + 1.0))
        Dh = np.array([[float(found.x)]])
        M, M_rr = blocks(Dh)
        lam = float(np.linalg.eigvalsh(M_rr)[0])
    if not lam > 0:
        raise ExplicitControllerError(
            "X, Y: expected the Ĉ/B̂-free block of the discrete LMI positive definite for "
            f"some D̂; its smallest eigenvalue is {lam:.3e} at D̂ = {Dh.ravel()!r}"
        )
    r = np.r_[a1, np.arange(3 * n, M.shape[0])]
    R = np.linalg.inv(M_rr)
    U = np.vstack([b.B2, np.zeros((n + m1, m2)), b.D12])  # rows a1, b2, w, z
    G = M[np.ix_(r, b1)]
    Ch = -_quadratic_minimiser(U.T @ R @ U, "D12") @ (U.T @ R @ G)
    E = np.hstack([np.zeros((p2, n)), b.C2, b.D21, np.zeros((p2, b.p1))])  # columns a1, b2, w, z
    G = M[np.ix_(a2, r)]
    Bh = -(G @ R @ E.T) @ _quadratic_minimiser(E @ R @ E.T, "D21")
    values = {"X": X, "Y": Y, "Bh": Bh, "Ch": Ch, "Dh": Dh}
    values["Ah"] = explicit_Ah_discrete(b, values, gamma)
    return values


def explicit_controller(
    b: PlantPartition, X: np.ndarray, Y: np.ndarray, gamma: float
) -> ControllerMatrices:
    """The closed-form H∞ controller (``u = K y``, ``D22 = 0``) from ``X, Y`` at ``gamma``.

    :func:`explicit_variables` followed by
    :func:`lmi_design.reconstruct.controller_from_variables`; shapes as there.

    Raises
    ------
    ExplicitControllerError
        As :func:`explicit_variables`.
    """
    return controller_from_variables(b, explicit_variables(b, X, Y, gamma))
