"""Discrete LQR: the terminal cost of the MPC and its last-resort fallback law.

The infinite-horizon problem ``min Σ_k x_kᵀ Q x_k + 2 x_kᵀ S u_k + u_kᵀ R u_k`` subject to
``x_{k+1} = A x_k + B u_k`` has the value ``x_0ᵀ P x_0`` with ``P`` the stabilising solution of
the discrete algebraic Riccati equation (DARE)

.. math::  P = Aᵀ P A − (Aᵀ P B + S)(R + Bᵀ P B)^{-1}(Bᵀ P A + Sᵀ) + Q,

and the optimal law ``u = −K x`` with ``K = (R + Bᵀ P B)^{-1}(Bᵀ P A + Sᵀ)`` (``S = 0`` unless
the MPC's input target moves with the state, see :mod:`mpc.spec`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mpc.errors import NotStabilizable
from mpc.validation import FloatArray


@dataclass(frozen=True)
class LQRSolution:
    """The stabilising DARE solution.

    Attributes
    ----------
    P : ndarray, shape (n_x, n_x)
        Cost-to-go matrix (symmetric, positive semidefinite).
    K : ndarray, shape (n_u, n_x)
        Optimal gain of ``u = −K x``.
    closed_loop_eigenvalues : ndarray, shape (n_x,)
        Eigenvalues of ``A − B K`` (all inside the unit circle).
    """

    P: FloatArray
    K: FloatArray
    closed_loop_eigenvalues: np.ndarray


def uncontrollable_unstable_modes(A: FloatArray, B: FloatArray, *, tol: float = 1e-9) -> np.ndarray:
    """Eigenvalues λ of ``A`` with ``|λ| ≥ 1`` that fail the PBH rank test ``rank[A − λI, B] = n``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    tol : float
        Relative singular-value threshold of the rank test.

    Returns
    -------
    ndarray
        The offending eigenvalues (empty when (A, B) is stabilisable).
    """
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-9:
            continue
        M = np.hstack([A - lam * np.eye(n), B])
        s = np.linalg.svd(M, compute_uv=False)
        if s[-1] <= tol * max(1.0, s[0]):
            bad.append(lam)
    return np.array(bad)


def solve_lqr(
    A: FloatArray,
    B: FloatArray,
    Q: FloatArray,
    R: FloatArray,
    *,
    S: FloatArray | None = None,
) -> LQRSolution:
    """Solve the DARE for the stabilising ``P`` and the LQR gain ``K``.

    Parameters
    ----------
    A : ndarray, shape (n_x, n_x)
    B : ndarray, shape (n_x, n_u)
    Q : ndarray, shape (n_x, n_x)
        State weight, positive semidefinite.
    R : ndarray, shape (n_u, n_u)
        Input weight, positive definite.
    S : ndarray, shape (n_x, n_u), optional
        Cross weight (default 0); ``[[Q, S], [Sᵀ, R]]`` must be positive semidefinite.

    Raises
    ------
    NotStabilizable
        If (A, B) has an uncontrollable mode with ``|λ| ≥ 1``.

    Examples
    --------
    >>> import numpy as np
    >>> sol = solve_lqr(np.array([[1.0]]), np.array([[1.0]]), np.eye(1), np.eye(1))
    >>> round(float(sol.P[0, 0]), 6)  # P² − P − 1 = 0
    1.618034
    """
    bad = uncontrollable_unstable_modes(A, B)
    if bad.size:
        raise NotStabilizable(bad)
    S = np.zeros(B.shape) if S is None else S
    P = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
    P = 0.5 * (P + P.T)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + S.T)
    eig = np.linalg.eigvals(A - B @ K)
    return LQRSolution(P=P, K=K, closed_loop_eigenvalues=eig)
