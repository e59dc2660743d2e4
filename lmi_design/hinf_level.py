"""The optimal-level H∞ LMI problem in a DPP form: compiled once per shape, re-solved per plant.

The projected LMIs of :mod:`lmi_design.hinf_lmi` contain sandwiched products
``N_Xᵀ (A X + X Aᵀ) N_X`` (parameter · variable · parameter), which cvxpy cannot
parametrise (not DPP).  Writing the X-condition as

.. math::

    F_X = V^T M_X(X) V,\\qquad M_X(X) = L X J^T + J X L^T - γ E + B_c,

with ``J = [I; 0; 0]``, ``L = [A; C_1; 0]``, ``E = blkdiag(0, I_{p1}, I_{m1})``,
``B_c = [[0, 0, B_1], [0, 0, D_{11}], [B_1^T, D_{11}^T, 0]]`` and ``V = blkdiag(N_X, I) W``
(``W`` an optional congruence scaling), and the variable as ``X = T_X X_s T_X^T`` (an optional
variable scaling), gives

.. math::

    F_X = G X_s H + H^T X_s G^T - γ Q + C_0,\\quad
    G = V^T L T_X,\\ H = T_X^T J^T V,\\ Q = V^T E V,\\ C_0 = V^T B_c V,

in which ``G, H, Q, C_0`` are parameters and the sandwich enters as
``vec(G X_s H + Hᵀ X_s Gᵀ) = (Hᵀ⊗G + G⊗Hᵀ) D svec(X_s)`` with ``D`` the duplication matrix:
one parameter matrix times the variable (DPP), the same solver variables as the plain form
(auxiliary variables ``Z = X_s H`` were tried: 3× the KKT size, 6× slower per iteration).
Discrete time uses the Schur complement of the form of :mod:`lmi_design.hinf_lmi` on its
``−X`` block (Gahinet & Apkarian 1994, Thm 5.3: ``L X Lᵀ − J X Jᵀ − γE + B_c``, linear in ``X``),
``F_X = G X_s Gᵀ − Hᵀ X_s H − γQ + C_0``: equivalent for ``X ≻ 0`` (which the coupling
implies), a cone of ``k`` instead of ``k + n`` (order 10: 13 instead of 23; the dense cone blocks
dominate the interior-point cost).  The Y-condition is the same with the dual
data ``(Aᵀ, C_1ᵀ, B_1ᵀ, D_{11}ᵀ)``.  The coupling ``[[X, I], [I, Y]] ⪰ 0`` becomes
``[[X_s, T_X^{-1}T_Y^{-T}], [·, Y_s]] ⪰ 0`` and the strictness ``F ⪯ −ε I`` (of the unscaled
projected LMI) becomes ``F ⪯ −ε VᵀV``; both exactly equivalent.

The scalings exist for the refinement solve: on random plants with rank-one ``B_1``, ``C_1``
the optimal ``X, Y`` have eigenvalues over several decades (they are inverse Riccati
solutions), and Clarabel's PSD-cone equilibration is one scalar per cone, so a solve on
coordinates taken from a first solution (``X_s, Y_s ≈ I``, LMI diagonals ≈ 1) is what reaches
the optimum to ~1e-5 instead of ~1e-3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.hinf_lmi import null_space_bases
from lmi_design.partition import PlantPartition
from lmi_design.solvers import STRICTNESS

CANON_BACKEND = "COO"
"""cvxpy canonicalisation backend of the level and margin problems (``canon_backend=`` of
``Problem.solve``; it only changes how the first solve compiles the DPP parameter map: the
Clarabel data ``A, b, c`` came out identical, entry for entry, on S&P 2.11 and a random order-6
plant).  Measured on fresh level problems, medians of 4 (``get_problem_data``): S&P 2.11
20.9 ms with cvxpy's default, 17.3 ms with ``"COO"``; order 10 equal (21 ms).  (An explicit
``canon_backend="CPP"`` is far slower at order 10, 285 ms: that backend loops over every
parameter entry in Python; the default did not take that path there.)  The rebuild LMI of
:mod:`lmi_design.reconstruct` keeps the default (41 ms against 103 ms with ``"COO"`` on S&P
2.11)."""


@dataclass(frozen=True)
class LevelShape:
    """What fixes the structure of a level problem (the cache key, with the solver).

    Attributes
    ----------
    n, m1, p1 : int
        States, exogenous inputs, performance outputs.
    k_x, k_y : int
        Columns of the null-space bases ``N_X`` (of ``[B2ᵀ D12ᵀ]``) and ``N_Y`` (of
        ``[C2 D21]``).
    discrete : bool
    bounded : bool
        Whether ``X, Y`` carry an upper bound.
    """

    n: int
    m1: int
    p1: int
    k_x: int
    k_y: int
    discrete: bool
    bounded: bool


@dataclass(frozen=True)
class LevelScaling:
    """Coordinates of a level solve: ``X = T_X X_s T_Xᵀ``, ``Y = T_Y Y_s T_Yᵀ`` and the
    right congruence factors ``W_X``, ``W_Y`` of the two LMIs (square, invertible)."""

    T_X: np.ndarray
    T_Y: np.ndarray
    W_X: np.ndarray
    W_Y: np.ndarray


def duplication_matrix(n: int) -> np.ndarray:
    """``D`` with ``vec(X) = D·svec(X)`` for symmetric ``X`` (column-major ``vec``; ``svec`` the
    lower triangle column by column), shape ``(n², n(n+1)/2)``."""
    D = np.zeros((n * n, n * (n + 1) // 2))
    col = 0
    for j in range(n):
        for i in range(j, n):
            D[i + j * n, col] = 1.0
            D[j + i * n, col] = 1.0
            col += 1
    return D


def lower_rows(k: int) -> np.ndarray:
    """Row indices of the lower triangle of a ``k × k`` matrix in column-major ``vec``, in the
    ``svec`` order of :func:`duplication_matrix` (so ``vec(F)[lower_rows(k)] = svec(F)``)."""
    return np.array([i + j * k for j in range(k) for i in range(j, k)], dtype=int)


class _SideParameters:
    """Parameters of one projected LMI (X side or Y side), in half-vectorised form.

    The LMI is affine in ``svec(X_s)`` and ``γ``: ``svec(F) = K svec(X_s) − γ q + c`` with the
    sandwich's Kronecker operator restricted to the lower triangle,
    ``K = [(Hᵀ ⊗ G + G ⊗ Hᵀ) D]_{lower rows}`` (``D`` the duplication matrix; the operator maps
    symmetric ``X_s`` to symmetric matrices, so the upper rows repeat the lower ones), ``q =
    svec(Q)`` and ``c = svec(C_0 + S)`` (the strictness ``F ⪯ −S`` folded into the constant).
    The constraint is ``unsvec(·) ⪯ 0`` through a constant duplication.  A parameter times a
    variable (DPP), as many solver variables and the same cone rows as the full ``k × k`` form,
    about half the parameter entries (what cvxpy's first compile costs grows with).
    """

    def __init__(self, n: int, k: int, discrete: bool, tag: str) -> None:
        self.n, self.k = n, k
        kt = k * (k + 1) // 2
        self.K = cp.Parameter((kt, n * (n + 1) // 2), name=f"K_{tag}")
        self.q = cp.Parameter(kt, name=f"q_{tag}")
        self.c = cp.Parameter(kt, name=f"c_{tag}")
        self.bound = cp.Parameter((n, n), name=f"bound_{tag}")
        self._dup = duplication_matrix(n)
        self._dup_k = duplication_matrix(k)
        self._lower = lower_rows(k)
        # Numeric copies of the last assignment (F's value without the strictness).
        self.Q = np.zeros((k, k))
        self.C0 = np.zeros((k, k))
        self.S = np.zeros((k, k))

    def matrix(self, svec_F: Any) -> Any:
        """``unsvec``: the symmetric ``k × k`` matrix (expression) of a half-vectorised one."""
        return cp.reshape(self._dup_k @ svec_F, (self.k, self.k), order="F")

    def lmi(self, xs: cp.Variable, gamma: cp.Variable | None) -> list:
        """``F(X_s, γ) ⪯ −S`` (``gamma=None``: the level is already in ``c``)."""
        affine = self.K @ xs + self.c
        if gamma is not None:
            affine = affine - gamma * self.q
        return [self.matrix(affine) << 0]

    def svec(self, M: np.ndarray) -> np.ndarray:
        """Lower triangle of a symmetric ``k × k`` array, in ``svec`` order."""
        return M.reshape(-1, order="F")[self._lower]

    def set_constant(self, C: np.ndarray) -> None:
        """Set ``c = svec(C + S)`` for a constant term ``C`` (k, k) (e.g. ``C_0 − γQ``)."""
        alg.set_parameter(self.c, self.svec(C + self.S))

    def value(self, xs: np.ndarray, gamma: float) -> np.ndarray:
        """``F(X_s, γ)`` (k, k) at numeric values, without the strictness."""
        K = alg.value(self.K)
        full = self._dup_k @ (K @ xs)
        F = full.reshape((self.k, self.k), order="F") - gamma * self.Q + self.C0
        return (F + F.T) / 2

    def assign(
        self,
        A: np.ndarray,
        B1: np.ndarray,
        C1: np.ndarray,
        D11: np.ndarray,
        N: np.ndarray,
        T: np.ndarray,
        W: np.ndarray,
        bound: float | None,
        discrete: bool,
        strictness: float,
        scaled_strictness: bool = False,
    ) -> None:
        n = B1.shape[0]
        p1 = C1.shape[0]
        # V = blkdiag(N, I_m1) W and the products with L = [A; C1; 0], J = [I; 0; 0],
        # E = blkdiag(0, I_{p1+m1}) and B_c written out by row blocks of V (the same numbers as
        # the dense products, without forming them: this runs on every parameter update).
        k0 = N.shape[1]
        V = np.vstack([N @ W[:k0], W[k0:]])
        V_x, V_z, V_w = V[:n], V[n : n + p1], V[n + p1 :]
        G = (V_x.T @ A + V_z.T @ C1) @ T
        H = T.T @ V_x
        Q = V[n:].T @ V[n:]
        coupling = V[: n + p1].T @ np.vstack([B1, D11]) @ V_w
        if discrete:  # G X_s Gᵀ − Hᵀ X_s H: L X Lᵀ and the (−X) block of M₀, congruenced
            K = np.kron(G, G) - np.kron(H.T, H.T)
        else:
            K = np.kron(H.T, G) + np.kron(G, H.T)
        alg.set_parameter(self.K, K[self._lower] @ self._dup)
        self.Q = (Q + Q.T) / 2
        self.C0 = coupling + coupling.T
        S = np.eye(V.shape[1]) if scaled_strictness else V.T @ V
        self.S = strictness * (S + S.T) / 2
        alg.set_parameter(self.q, self.svec(self.Q))
        self.set_constant(self.C0)
        T_inv = np.linalg.inv(T)
        Bx = T_inv @ T_inv.T
        alg.set_parameter(self.bound, (1.0 if bound is None else bound) * (Bx + Bx.T) / 2)


class LevelProblem:
    """``minimise γ`` subject to the projected H∞ LMIs, for every plant of one :class:`LevelShape`.

    Build once (through :data:`lmi_design.problem_cache.PROBLEM_CACHE`), then
    :meth:`assign` a plant and solve ``problem`` with :func:`lmi_design.solvers.solve`;
    :meth:`solution` returns ``(γ, X, Y)`` in the plant's coordinates.
    """

    def __init__(self, shape: LevelShape) -> None:
        self.shape = shape
        n = shape.n
        kx, ky = shape.k_x + shape.m1, shape.k_y + shape.p1
        self.x_side = _SideParameters(n, kx, shape.discrete, "X")
        self.y_side = _SideParameters(n, ky, shape.discrete, "Y")
        self.coupling_offdiag = cp.Parameter((n, n), name="Txinv_TyinvT")
        self.coupling_margin = cp.Parameter(nonneg=True, name="coupling_margin", value=0.0)
        dup = duplication_matrix(n)
        self.xs = cp.Variable(n * (n + 1) // 2, name="svec_Xs")
        self.ys = cp.Variable(n * (n + 1) // 2, name="svec_Ys")
        self.Xs = cp.reshape(dup @ self.xs, (n, n), order="F")
        self.Ys = cp.reshape(dup @ self.ys, (n, n), order="F")
        self.gamma = cp.Variable(nonneg=True, name="gamma")
        C = self.coupling_offdiag
        constraints = [
            *self.x_side.lmi(self.xs, self.gamma),
            *self.y_side.lmi(self.ys, self.gamma),
            cp.bmat([[self.Xs, C], [C.T, self.Ys]]) >> self.coupling_margin * np.eye(2 * n),
        ]
        if shape.bounded:
            constraints += [self.Xs << self.x_side.bound, self.Ys << self.y_side.bound]
        self.problem = cp.Problem(cp.Minimize(self.gamma), constraints)
        self._T_X = np.eye(n)
        self._T_Y = np.eye(n)

    def assign(
        self,
        b: PlantPartition,
        *,
        bound: float | None = None,
        scaling: LevelScaling | None = None,
        strictness: float = STRICTNESS,
        scaled_strictness: bool = False,
    ) -> None:
        """Set the parameters to plant ``b`` (``D22`` is ignored) in the coordinates ``scaling``.

        ``scaled_strictness``: impose the margins in the solve's coordinates, ``F_s ⪯ −ε I`` for
        the congruenced LMIs ``F_s = Wᵀ F W`` and ``[[X_s, ·], [·, Y_s]] ⪰ ε I`` (relative to
        the solution the coordinates came from, see :func:`slack_congruence`); otherwise
        ``F ⪯ −ε I`` on the unscaled projected LMIs and a plain coupling ``⪰ 0``.

        Raises
        ------
        ValueError
            ``b`` or ``bound`` does not fit the shape this problem was built for.
        """
        shape = level_shape(b, bounded=bound is not None)
        if shape != self.shape:
            raise ValueError(f"b: expected a plant of shape {self.shape}; got {shape}")
        N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
        n = b.n
        if scaling is None:
            kx, ky = N_X.shape[1] + b.m1, N_Y.shape[1] + b.p1
            scaling = LevelScaling(np.eye(n), np.eye(n), np.eye(kx), np.eye(ky))
        d, eps, rel = shape.discrete, strictness, scaled_strictness
        self.x_side.assign(
            b.A, b.B1, b.C1, b.D11, N_X, scaling.T_X, scaling.W_X, bound, d, eps, rel
        )
        self.y_side.assign(
            b.A.T, b.C1.T, b.B1.T, b.D11.T, N_Y, scaling.T_Y, scaling.W_Y, bound, d, eps, rel
        )
        self.coupling_margin.value = strictness if scaled_strictness else 0.0
        alg.set_parameter(
            self.coupling_offdiag, np.linalg.solve(scaling.T_X, np.linalg.inv(scaling.T_Y).T)
        )
        self._T_X, self._T_Y = scaling.T_X, scaling.T_Y

    def lmi_values(self) -> tuple[np.ndarray, np.ndarray]:
        """The two LMIs ``F_X, F_Y`` (shapes (k_X, k_X), (k_Y, k_Y)) at the last solution, in the
        solve's coordinates (the plain projected LMIs when no scaling was assigned)."""
        gamma = float(alg.value(self.gamma))
        F_X = self.x_side.value(alg.value(self.xs), gamma)
        F_Y = self.y_side.value(alg.value(self.ys), gamma)
        return F_X, F_Y

    def solution(self) -> tuple[float, np.ndarray, np.ndarray]:
        """``(γ, X, Y)`` of the last solve, in the coordinates of the assigned plant."""
        Xs, Ys = alg.value(self.Xs), alg.value(self.Ys)
        X = self._T_X @ Xs @ self._T_X.T
        Y = self._T_Y @ Ys @ self._T_Y.T
        return float(alg.value(self.gamma)), (X + X.T) / 2, (Y + Y.T) / 2


def level_shape(b: PlantPartition, *, bounded: bool) -> LevelShape:
    """The :class:`LevelShape` of plant ``b``."""
    N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
    return LevelShape(b.n, b.m1, b.p1, N_X.shape[1], N_Y.shape[1], b.is_discrete, bounded)


SLACK_CLAMP: float = 1e-3
"""Smallest slack eigenvalue normalised by :func:`slack_congruence`, relative to the largest."""


def slack_congruence(F: np.ndarray, clamp: float = SLACK_CLAMP) -> np.ndarray:
    """Right factor ``W`` with ``Wᵀ(−F)W ≈ I`` for a solution's LMI ``F ⪯ 0``, shape (k, k).

    ``−F = U diag(w) Uᵀ`` and ``W = U diag(max(w, clamp·max w))^{-1/2}``: the congruence that
    makes the slack of the LMI the identity, except that eigenvalues below ``clamp`` (relative)
    are raised to it (they are the directions where the optimum drops rank).
    """
    w, U = np.linalg.eigh(-(F + F.T) / 2)
    top = float(w[-1]) if w.size and w[-1] > 0 else 1.0
    w = np.maximum(w, clamp * top)
    return U / np.sqrt(w)[None, :]
