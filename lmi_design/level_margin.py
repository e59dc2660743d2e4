"""Conditioning re-solve of the projected H∞ LMIs at a fixed (backed-off) level.

``maximise t`` subject to the two projected LMIs of :mod:`lmi_design.hinf_level` at a fixed
level ``γ`` (``F_X, F_Y ⪯ −ε VᵀV``), ``[[X, I], [I, Y]] ⪰ tI`` and ``X, Y ⪯ bound·I``: the
``X, Y`` the closed-form controller of :mod:`lmi_design.explicit_controller` is built from.
Its cones are those of the level problem (``k_X + m1``, ``k_Y + p1`` and ``2n``), much smaller
than the rebuild LMI of :mod:`lmi_design.reconstruct` (``n + m1 + p1`` twice, with the
controller variables ``B̂, Ĉ, D̂``), and it has only ``X, Y`` and ``t`` as variables.  The level
enters through the constant term (``C0 − γQ``, one parameter), so the problem is DPP and
compiled once per :class:`lmi_design.hinf_level.LevelShape`.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.hinf_level import LevelShape, _SideParameters, duplication_matrix, level_shape
from lmi_design.hinf_lmi import null_space_bases
from lmi_design.partition import PlantPartition
from lmi_design.solvers import STRICTNESS


class LevelMarginProblem:
    """``maximise t`` over the projected LMIs at a fixed level, for one bounded :class:`LevelShape`.

    :meth:`assign` a plant, a level and a bound, solve ``problem`` with
    :func:`lmi_design.solvers.solve`; :meth:`solution` returns ``(t, X, Y)``.
    """

    def __init__(self, shape: LevelShape) -> None:
        if not shape.bounded:
            raise ValueError("shape: expected a bounded LevelShape; got bounded=False")
        self.shape = shape
        n = shape.n
        kx, ky = shape.k_x + shape.m1, shape.k_y + shape.p1
        self.x_side = _SideParameters(n, kx, shape.discrete, "X")
        self.y_side = _SideParameters(n, ky, shape.discrete, "Y")
        dup = duplication_matrix(n)
        self.xs = cp.Variable(n * (n + 1) // 2, name="svec_X")
        self.ys = cp.Variable(n * (n + 1) // 2, name="svec_Y")
        self.X = cp.reshape(dup @ self.xs, (n, n), order="F")
        self.Y = cp.reshape(dup @ self.ys, (n, n), order="F")
        self.margin = cp.Variable(name="t")
        self.bound = cp.Parameter(nonneg=True, name="bound")
        constraints = [
            *self.x_side.lmi(self.xs, None),
            *self.y_side.lmi(self.ys, None),
            cp.bmat([[self.X, np.eye(n)], [np.eye(n), self.Y]]) >> self.margin * np.eye(2 * n),
            self.X << self.bound * np.eye(n),
            self.Y << self.bound * np.eye(n),
        ]
        self.problem = cp.Problem(cp.Maximize(self.margin), constraints)
        self.gamma = np.nan

    def assign(
        self, b: PlantPartition, *, gamma: float, bound: float, strictness: float = STRICTNESS
    ) -> None:
        """Set plant ``b`` (``D22`` ignored), the level ``gamma`` and the bound on ``X, Y``.

        Raises
        ------
        ValueError
            ``b`` does not fit the shape, or ``gamma``/``bound`` not finite and > 0.
        """
        shape = level_shape(b, bounded=True)
        if shape != self.shape:
            raise ValueError(f"b: expected a plant of shape {self.shape}; got {shape}")
        for name, value in (("gamma", gamma), ("bound", bound)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a finite value > 0; got {value!r}")
        N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
        n, d = b.n, b.is_discrete
        I_n = np.eye(n)
        sides = (
            (self.x_side, (b.A, b.B1, b.C1, b.D11), N_X),
            (self.y_side, (b.A.T, b.C1.T, b.B1.T, b.D11.T), N_Y),
        )
        for side, (A, B1, C1, D11), N in sides:
            k = N.shape[1] + B1.shape[1]
            side.assign(A, B1, C1, D11, N, I_n, np.eye(k), None, d, strictness)
            side.set_constant(side.C0 - gamma * side.Q)
        self.bound.value = float(bound)
        self.gamma = float(gamma)

    def solution(self) -> tuple[float, np.ndarray, np.ndarray]:
        """``(t, X, Y)`` of the last solve, ``X, Y`` of shape (n, n) in the plant's coordinates."""
        X, Y = alg.value(self.X), alg.value(self.Y)
        return float(alg.value(self.margin)), (X + X.T) / 2, (Y + Y.T) / 2
