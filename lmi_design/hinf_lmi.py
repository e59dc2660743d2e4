"""Output-feedback H∞ LMIs of Gahinet & Apkarian (projection lemma), reusable for re-solves.

Continuous time (Gahinet & Apkarian, Int. J. Robust Nonlinear Control 4, 1994, Thm 4.3): a
controller of order ``n`` with ``‖lft(P, K)‖∞ < γ`` exists iff there are symmetric ``X, Y`` with

.. math::

    \\begin{bmatrix} N_X & 0 \\\\ 0 & I\\end{bmatrix}^T
    \\begin{bmatrix} AX + XA^T & XC_1^T & B_1 \\\\ C_1X & -γI & D_{11} \\\\
    B_1^T & D_{11}^T & -γI \\end{bmatrix}
    \\begin{bmatrix} N_X & 0 \\\\ 0 & I\\end{bmatrix} \\prec 0, \\qquad
    \\begin{bmatrix} N_Y & 0 \\\\ 0 & I\\end{bmatrix}^T
    \\begin{bmatrix} A^TY + YA & YB_1 & C_1^T \\\\ B_1^TY & -γI & D_{11}^T \\\\
    C_1 & D_{11} & -γI \\end{bmatrix}
    \\begin{bmatrix} N_Y & 0 \\\\ 0 & I\\end{bmatrix} \\prec 0, \\qquad
    \\begin{bmatrix} X & I \\\\ I & Y \\end{bmatrix} \\succeq 0,

with ``N_X`` an orthonormal basis of ``ker [B2ᵀ D12ᵀ]`` and ``N_Y`` one of ``ker [C2 D21]``.
Discrete time (ibid., Thm 5.3) replaces the Lyapunov blocks by ``A X Aᵀ − X`` etc.; here the
equivalent Schur-complemented form, linear in ``A, B1, C1`` times a variable (hence DPP when they
are cvxpy parameters), is used:

.. math::

    \\begin{bmatrix} N^T M_0(X, γ) N & N^T L X \\\\ X L^T N & -X \\end{bmatrix} \\prec 0,\\quad
    M_0 = \\begin{bmatrix} -X & 0 & B_1 \\\\ 0 & -γI & D_{11} \\\\ B_1^T & D_{11}^T & -γI
    \\end{bmatrix},\\ L = \\begin{bmatrix} A \\\\ C_1 \\\\ 0 \\end{bmatrix},

and its dual in ``Y`` with ``(Aᵀ, C1ᵀ, B1ᵀ)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg

from lmi_design import _algebra as alg
from lmi_design.errors import PartitionError
from lmi_design.solvers import STRICTNESS

MatrixLike = Any
"""A numpy array or a cvxpy affine expression (of ``cp.Parameter`` objects)."""


@dataclass(frozen=True)
class HinfFeasibilityProblem:
    """A compiled projected H∞ LMI problem and its variables.

    Attributes
    ----------
    problem : cvxpy.Problem
        ``minimize γ`` when ``gamma`` was ``None``, else a feasibility problem. DPP-compliant:
        changing the values of the parameters the plant data were built from, and re-solving,
        reuses the compiled problem.
    X : cvxpy.Variable, shape (n, n)
        Symmetric; appears as ``AX + XAᵀ`` (the "controllability" Lyapunov variable).
    Y : cvxpy.Variable, shape (n, n)
        Symmetric; appears as ``AᵀY + YA``.
    gamma : cvxpy.Variable or cvxpy.Parameter or float
        The performance level: a variable when optimised, else what was passed.
    N_X : ndarray, shape (n + p1, k_X)
        Orthonormal basis of ``ker [B2ᵀ D12ᵀ]``.
    N_Y : ndarray, shape (n + m1, k_Y)
        Orthonormal basis of ``ker [C2 D21]``.
    lmi_x, lmi_y, coupling : cvxpy.Constraint
        The three LMIs (``lmi_x``, ``lmi_y`` are ``F ⪯ −ε I``).
    discrete : bool
        Whether the discrete-time conditions were built.
    strictness : float
        The margin ``ε``.
    """

    problem: cp.Problem
    X: cp.Variable
    Y: cp.Variable
    gamma: cp.Variable | cp.Parameter | float
    N_X: np.ndarray
    N_Y: np.ndarray
    lmi_x: cp.Constraint
    lmi_y: cp.Constraint
    coupling: cp.Constraint
    discrete: bool
    strictness: float

    @property
    def gamma_value(self) -> float:
        """Numeric value of γ after a solve (or the fixed value)."""
        g = self.gamma
        return float(alg.value(g)) if isinstance(g, cp.Expression) else float(g)


def projected_lmis(
    A: MatrixLike,
    B1: MatrixLike,
    C1: MatrixLike,
    D11: MatrixLike,
    N_X: np.ndarray,
    N_Y: np.ndarray,
    X: MatrixLike,
    Y: MatrixLike,
    gamma: MatrixLike,
    *,
    discrete: bool,
) -> tuple[Any, Any]:
    """Left-hand sides ``(F_X, F_Y)`` of the two projected H∞ LMIs (``≺ 0`` is required).

    Works on numpy arrays (certificate evaluation) and cvxpy expressions (constraints) alike.

    Parameters
    ----------
    A, B1, C1, D11 : ndarray or cvxpy expression
        Plant blocks, shapes (n, n), (n, m1), (p1, n), (p1, m1).
    N_X, N_Y : ndarray
        Null-space bases from :func:`null_space_bases`.
    X, Y : ndarray or cvxpy expression, shape (n, n)
    gamma : float or cvxpy scalar expression
    discrete : bool
        Discrete-time (Schur-complemented) form when True.

    Returns
    -------
    F_X, F_Y : symmetric matrices (numpy or cvxpy)
    """
    n, m1 = alg.shape_of(B1)
    p1 = alg.shape_of(C1)[0]
    I_w, I_z = np.eye(m1), np.eye(p1)
    T_X = scipy.linalg.block_diag(N_X, I_w)
    T_Y = scipy.linalg.block_diag(N_Y, I_z)
    if not discrete:
        M_X = alg.bmat(
            [
                [A @ X + X @ A.T, X @ C1.T, B1],
                [C1 @ X, -gamma * I_z, D11],
                [B1.T, D11.T, -gamma * I_w],
            ]
        )
        M_Y = alg.bmat(
            [
                [A.T @ Y + Y @ A, Y @ B1, C1.T],
                [B1.T @ Y, -gamma * I_w, D11.T],
                [C1, D11, -gamma * I_z],
            ]
        )
        return alg.sym(T_X.T @ M_X @ T_X), alg.sym(T_Y.T @ M_Y @ T_Y)
    M0_X = alg.bmat(
        [
            [-X, np.zeros((n, p1)), B1],
            [np.zeros((p1, n)), -gamma * I_z, D11],
            [B1.T, D11.T, -gamma * I_w],
        ]
    )
    L_X = alg.vstack([A, C1, np.zeros((m1, n))])
    M0_Y = alg.bmat(
        [
            [-Y, np.zeros((n, m1)), C1.T],
            [np.zeros((m1, n)), -gamma * I_w, D11.T],
            [C1, D11, -gamma * I_z],
        ]
    )
    L_Y = alg.vstack([A.T, B1.T, np.zeros((p1, n))])
    F_X = alg.bmat([[T_X.T @ M0_X @ T_X, T_X.T @ L_X @ X], [X @ L_X.T @ T_X, -X]])
    F_Y = alg.bmat([[T_Y.T @ M0_Y @ T_Y, T_Y.T @ L_Y @ Y], [Y @ L_Y.T @ T_Y, -Y]])
    return alg.sym(F_X), alg.sym(F_Y)


def null_space_bases(
    B2: np.ndarray, C2: np.ndarray, D12: np.ndarray, D21: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases ``N_X`` of ``ker [B2ᵀ D12ᵀ]`` and ``N_Y`` of ``ker [C2 D21]``.

    A synthesis asks for the bases of one plant a dozen times (shape keys, parameter updates,
    proofs): the last few are memoised by the bytes of the inputs, so a repeat costs a hash
    instead of two SVDs (fresh copies are returned).

    Returns
    -------
    N_X : ndarray, shape (n + p1, k_X)
    N_Y : ndarray, shape (n + m1, k_Y)
    """
    key = tuple(_array_key(M) for M in (B2, C2, D12, D21))
    N_X, N_Y = _null_space_bases_cached(key)
    return N_X.copy(), N_Y.copy()


def _array_key(M: np.ndarray) -> tuple[tuple[int, ...], bytes]:
    array = np.ascontiguousarray(M, dtype=float)
    return array.shape, array.tobytes()


@functools.lru_cache(maxsize=16)
def _null_space_bases_cached(
    key: tuple[tuple[tuple[int, ...], bytes], ...],
) -> tuple[np.ndarray, np.ndarray]:
    B2, C2, D12, D21 = (np.frombuffer(data, dtype=float).reshape(shape) for shape, data in key)
    N_X = alg.null_basis(np.hstack([B2.T, D12.T]))
    N_Y = alg.null_basis(np.hstack([C2, D21]))
    return N_X, N_Y


def _check_block(name: str, value: MatrixLike, shape: tuple[int, int]) -> None:
    got = tuple(int(s) for s in value.shape) if hasattr(value, "shape") else None
    if got != shape:
        raise PartitionError(name, f"shape {shape}", got)
    if not alg.is_expression(value) and not np.all(np.isfinite(value)):
        raise PartitionError(name, "finite entries", "NaN or inf")


def build_hinf_feasibility(
    A: MatrixLike,
    B1: MatrixLike,
    B2: np.ndarray,
    C1: MatrixLike,
    C2: np.ndarray,
    D11: MatrixLike,
    D12: np.ndarray,
    D21: np.ndarray,
    *,
    gamma: float | cp.Parameter | None = 1.0,
    discrete: bool = False,
    strictness: float = STRICTNESS,
    bound: float | None = None,
    coupling_margin: float = 0.0,
) -> HinfFeasibilityProblem:
    """Build the projected output-feedback H∞ LMIs once, for many re-solves.

    ``A, B1, C1, D11`` may be numpy arrays **or** cvxpy affine expressions of ``cp.Parameter``
    objects (e.g. ``A0 + k * A1`` with ``k = cp.Parameter()``); the problem is DPP-compliant, so a
    bisection over such a parameter (or over ``gamma`` passed as a ``cp.Parameter``) only
    re-solves: set ``k.value`` and call :func:`lmi_design.solvers.solve` again.
    ``B2, C2, D12, D21`` must be numeric: they define the null-space bases. ``D22`` does not enter
    the existence conditions.

    Parameters
    ----------
    A : ndarray or expression, shape (n, n)
    B1 : ndarray or expression, shape (n, m1)
    B2 : ndarray, shape (n, m2)
    C1 : ndarray or expression, shape (p1, n)
    C2 : ndarray, shape (p2, n)
    D11 : ndarray or expression, shape (p1, m1)
    D12 : ndarray, shape (p1, m2)
    D21 : ndarray, shape (p2, m1)
    gamma : float, cvxpy.Parameter or None
        Level tested (feasibility problem), or ``None`` to minimise γ.
    discrete : bool
        Discrete-time bounded-real conditions (sampled plant) instead of continuous.
    strictness : float
        ``ε`` in ``F ⪯ −ε I`` (see the numerical policy in :mod:`lmi_design.solvers`).
    bound : float, optional
        Impose ``X ⪯ bound·I`` and ``Y ⪯ bound·I``: keeps singular problems (whose optimum is an
        infimum with unbounded X or Y) numerically bounded.
    coupling_margin : float
        Impose ``[[X, I], [I, Y]] ⪰ coupling_margin · I`` (0: the plain coupling condition).

    Returns
    -------
    HinfFeasibilityProblem

    Examples
    --------
    Bisection over a weight gain ``k`` entering ``C1`` (only re-solves after the first call):

    >>> import cvxpy as cp, numpy as np
    >>> from lmi_design.solvers import solve
    >>> k = cp.Parameter(nonneg=True)
    >>> A, B1, B2 = np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]])
    >>> C1 = k * np.array([[1.0], [0.0]])
    >>> C2, D11 = np.array([[1.0]]), np.zeros((2, 1))
    >>> D12, D21 = np.array([[0.0], [1.0]]), np.array([[1.0]])
    >>> lmi = build_hinf_feasibility(A, B1, B2, C1, C2, D11, D12, D21, gamma=1.0)
    >>> k.value = 0.5
    >>> solve(lmi.problem).status.has_solution
    True
    """
    for name, value in (("B2", B2), ("C2", C2), ("D12", D12), ("D21", D21)):
        if alg.is_expression(value):
            raise PartitionError(
                name, "a numpy array (it defines a null-space basis)", "a cvxpy expression"
            )
    B2 = np.asarray(B2, dtype=float)
    C2 = np.asarray(C2, dtype=float)
    D12 = np.asarray(D12, dtype=float)
    D21 = np.asarray(D21, dtype=float)
    if B2.ndim != 2 or C2.ndim != 2:
        raise PartitionError("B2/C2", "2-D arrays", (B2.shape, C2.shape))
    n, m2 = B2.shape
    p2 = C2.shape[0]
    m1 = alg.shape_of(B1)[1]
    p1 = alg.shape_of(C1)[0]
    _check_block("A", A, (n, n))
    _check_block("B1", B1, (n, m1))
    _check_block("C1", C1, (p1, n))
    _check_block("C2", C2, (p2, n))
    _check_block("D11", D11, (p1, m1))
    _check_block("D12", D12, (p1, m2))
    _check_block("D21", D21, (p2, m1))
    if not strictness >= 0:
        raise ValueError(f"strictness: expected ≥ 0; got {strictness!r}")

    N_X, N_Y = null_space_bases(B2, C2, D12, D21)
    X = cp.Variable((n, n), symmetric=True, name="X")
    Y = cp.Variable((n, n), symmetric=True, name="Y")
    if gamma is None:
        gamma_expr: cp.Variable | cp.Parameter | float = cp.Variable(nonneg=True, name="gamma")
        objective = cp.Minimize(gamma_expr)
    else:
        if not isinstance(gamma, cp.Parameter) and not (np.isfinite(gamma) and gamma > 0):
            raise ValueError(f"gamma: expected a finite level > 0 or None; got {gamma!r}")
        gamma_expr = gamma
        objective = cp.Minimize(0)
    F_X, F_Y = projected_lmis(A, B1, C1, D11, N_X, N_Y, X, Y, gamma_expr, discrete=discrete)
    lmi_x = F_X << -strictness * np.eye(F_X.shape[0])
    lmi_y = F_Y << -strictness * np.eye(F_Y.shape[0])
    coupling = cp.bmat([[X, np.eye(n)], [np.eye(n), Y]]) >> coupling_margin * np.eye(2 * n)
    constraints = [lmi_x, lmi_y, coupling]
    if bound is not None:
        constraints += [X << bound * np.eye(n), Y << bound * np.eye(n)]
    problem = cp.Problem(objective, constraints)
    return HinfFeasibilityProblem(
        problem, X, Y, gamma_expr, N_X, N_Y, lmi_x, lmi_y, coupling, discrete, strictness
    )
