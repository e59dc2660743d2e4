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
import scipy.linalg

from lmi_design import _algebra as alg
from lmi_design.hinf_lmi import null_space_bases
from lmi_design.partition import PlantPartition
from lmi_design.solvers import STRICTNESS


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


class _SideParameters:
    """Parameters of one projected LMI (X side or Y side).

    The sandwiched term ``G X_s H + Hᵀ X_s Gᵀ`` enters through its Kronecker operator on the
    half-vectorised variable, ``K = (Hᵀ ⊗ G + G ⊗ Hᵀ) D`` (``D`` the duplication matrix), a
    parameter times a variable (DPP), with as many solver variables as the plain form.
    """

    def __init__(self, n: int, k: int, discrete: bool, tag: str) -> None:
        self.n, self.k = n, k
        self.K = cp.Parameter((k * k, n * (n + 1) // 2), name=f"K_{tag}")
        self.G = cp.Parameter((k, n), name=f"G_{tag}")
        self.Q = cp.Parameter((k, k), name=f"Q_{tag}")
        self.C0 = cp.Parameter((k, k), name=f"C0_{tag}")
        self.S = cp.Parameter((k, k), name=f"S_{tag}")
        self.bound = cp.Parameter((n, n), name=f"bound_{tag}")
        self._dup = duplication_matrix(n)

    def lmi(self, xs: cp.Variable, Xs: Any, gamma: cp.Variable, discrete: bool) -> list:
        k = self.k
        sandwich = cp.reshape(self.K @ xs, (k, k), order="F")
        F = sandwich - gamma * self.Q + self.C0
        return [alg.sym(F) << -self.S]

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
        n, m1 = B1.shape
        p1 = C1.shape[0]
        V = scipy.linalg.block_diag(N, np.eye(m1)) @ W
        L = np.vstack([A, C1, np.zeros((m1, n))])
        J = np.vstack([np.eye(n), np.zeros((p1 + m1, n))])
        E = scipy.linalg.block_diag(np.zeros((n, n)), np.eye(p1 + m1))
        Bc = np.zeros((n + p1 + m1, n + p1 + m1))
        Bc[: n + p1, n + p1 :] = np.vstack([B1, D11])
        Bc = Bc + Bc.T
        G = V.T @ L @ T
        H = T.T @ J.T @ V
        if discrete:  # G X_s Gᵀ − Hᵀ X_s H: L X Lᵀ and the (−X) block of M₀, congruenced
            K = np.kron(G, G) - np.kron(H.T, H.T)
        else:
            K = np.kron(H.T, G) + np.kron(G, H.T)
        alg.set_parameter(self.K, K @ self._dup)
        alg.set_parameter(self.G, G)
        Q = V.T @ E @ V
        alg.set_parameter(self.Q, (Q + Q.T) / 2)
        C0 = V.T @ Bc @ V
        alg.set_parameter(self.C0, (C0 + C0.T) / 2)
        T_inv = np.linalg.inv(T)
        S = np.eye(V.shape[1]) if scaled_strictness else V.T @ V
        alg.set_parameter(self.S, strictness * (S + S.T) / 2)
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
            *self.x_side.lmi(self.xs, self.Xs, self.gamma, shape.discrete),
            *self.y_side.lmi(self.ys, self.Ys, self.gamma, shape.discrete),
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
        out = []
        for side, xs in ((self.x_side, self.xs), (self.y_side, self.ys)):
            k = side.k
            F = (alg.value(side.K) @ alg.value(xs)).reshape((k, k), order="F")
            F = F - gamma * alg.value(side.Q) + alg.value(side.C0)
            out.append((F + F.T) / 2)
        return out[0], out[1]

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
