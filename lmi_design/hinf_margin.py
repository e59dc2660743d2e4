"""The fixed-level margin problem ``t*(γ)`` of the projected H∞ LMIs, and its root ``γ*``.

Why (measured on ``random_plant(10, 1000)``, ``(8, 801)`` and S&P Example 2.11): the
``minimise γ`` SDP of :mod:`lmi_design.hinf_level` stops with Clarabel's ``AlmostSolved``
(``OPTIMAL_INACCURATE``) at the *same iteration and the same level* for ``tol_feas`` and
``tol_gap`` of 1e-8, 1e-10 and 1e-12 (20 iterations, 5.2e-4 above the Riccati optimum on the
first), with a duality gap of 1e-7 relative: the interior-point method stalls (step length 0)
because at the optimum the LMIs and the coupling lose rank together and ``X, Y`` run off to
eigenvalues of 1e4; no tolerance moves it, and neither does the strictness margin (1e-6, 1e-8,
0 gave 5e-4, 7e-4, 1.1e-3).  The error is a property of the optimisation *over* ``γ``.

At a fixed level the problem

.. math::

    t^*(γ) = \\max t \\ \\text{s.t.}\\ F_X(X, γ) \\preceq -t\\,S_X,\\ F_Y(Y, γ) \\preceq -t\\,S_Y,\\
    \\begin{bmatrix} X & I \\\\ I & Y \\end{bmatrix} \\succeq t\\,I',\\ X, Y \\preceq β

is strictly feasible for every ``γ`` (lower ``t``), so the solver converges (no stall), and
``t*`` is concave and non-decreasing in ``γ`` (the LMIs are jointly affine in ``(X, Y, γ, t)``
and ``γ`` enters as ``−γQ``, ``Q ⪰ 0``); ``t*(γ) > 0`` exactly when ``γ`` is feasible with
``X, Y ⪯ β``.  A bracketed Illinois iteration on ``t*(γ) = 0`` (a parameter update and solve of
one compiled DPP problem per step) finds the optimum; the level reported is the lowest one whose
solution passes the double-precision check of :func:`lmi_design.level_check.proven_level`.
The problem is posed in the coordinates of a first solution (``X_s, Y_s ≈ I``) so ``t`` has the
same meaning for every direction.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from lmi_design.hinf_level import LevelScaling, LevelShape, _SideParameters, duplication_matrix
from lmi_design.hinf_lmi import null_space_bases
from lmi_design.partition import PlantPartition

_log = logging.getLogger(__name__)


class MarginProblem:
    """``maximise t`` at a fixed level ``γ`` (a parameter), for every plant of one shape.

    :meth:`assign` sets the plant, coordinates and bound; :meth:`set_level` sets ``γ`` (a
    parameter update: the compiled problem is reused); solve ``problem`` with
    :func:`lmi_design.solvers.solve`; :meth:`solution` returns ``(t, X, Y)``.
    """

    def __init__(self, shape: LevelShape) -> None:
        self.shape = shape
        n = shape.n
        kx, ky = shape.k_x + shape.m1, shape.k_y + shape.p1
        self.x_side = _SideParameters(n, kx, shape.discrete, "X")
        self.y_side = _SideParameters(n, ky, shape.discrete, "Y")
        self.const_x = cp.Parameter((kx, kx), name="C_gamma_X")
        self.const_y = cp.Parameter((ky, ky), name="C_gamma_Y")
        self.coupling_offdiag = cp.Parameter((n, n), name="Txinv_TyinvT")
        self.bound = cp.Parameter(nonneg=True, name="bound")
        dup = duplication_matrix(n)
        self.xs = cp.Variable(n * (n + 1) // 2, name="svec_Xs")
        self.ys = cp.Variable(n * (n + 1) // 2, name="svec_Ys")
        self.Xs = cp.reshape(dup @ self.xs, (n, n), order="F")
        self.Ys = cp.reshape(dup @ self.ys, (n, n), order="F")
        self.t = cp.Variable(name="t")
        C = self.coupling_offdiag
        cons = []
        for side, xs, const in (
            (self.x_side, self.xs, self.const_x),
            (self.y_side, self.ys, self.const_y),
        ):
            k = side.k
            F = cp.reshape(side.K @ xs, (k, k), order="F") + const
            cons.append((F + F.T) / 2 << -self.t * side.S)
        eye = np.eye(n)
        cons += [
            cp.bmat([[self.Xs, C], [C.T, self.Ys]]) >> self.t * np.eye(2 * n),
            self.Xs << self.bound * eye,
            self.Ys << self.bound * eye,
        ]
        self.problem = cp.Problem(cp.Maximize(self.t), cons)
        self._T_X = np.eye(n)
        self._T_Y = np.eye(n)

    def assign(self, b: PlantPartition, scaling: LevelScaling, bound: float) -> None:
        """Plant ``b`` in coordinates ``scaling`` with ``X_s, Y_s ⪯ bound·I``."""
        N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
        d = self.shape.discrete
        self.x_side.assign(b.A, b.B1, b.C1, b.D11, N_X, scaling.T_X, scaling.W_X, None, d, 1.0)
        self.y_side.assign(
            b.A.T, b.C1.T, b.B1.T, b.D11.T, N_Y, scaling.T_Y, scaling.W_Y, None, d, 1.0
        )
        self.coupling_offdiag.value = np.linalg.solve(scaling.T_X, np.linalg.inv(scaling.T_Y).T)
        self.bound.value = float(bound)
        self._T_X, self._T_Y = scaling.T_X, scaling.T_Y

    def set_level(self, gamma: float) -> None:
        """Fix the level ``γ`` (the constant term ``C₀ − γQ`` of both LMIs)."""
        for side, const in ((self.x_side, self.const_x), (self.y_side, self.const_y)):
            const.value = side.C0.value - gamma * side.Q.value

    def solution(self) -> tuple[float, np.ndarray, np.ndarray]:
        """``(t, X, Y)`` of the last solve, ``X, Y`` in the assigned plant's coordinates."""
        Xs, Ys = self.Xs.value, self.Ys.value
        X = self._T_X @ Xs @ self._T_X.T
        Y = self._T_Y @ Ys @ self._T_Y.T
        return float(self.t.value), (X + X.T) / 2, (Y + Y.T) / 2


@dataclass(frozen=True)
class MarginRoot:
    """Outcome of :func:`margin_root`."""

    level: float
    X: np.ndarray
    Y: np.ndarray
    lower: float
    solves: int
