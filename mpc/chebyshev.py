"""Chebyshev balls of polytopes: the small LPs of the mp-QP region exploration.

The largest ball ``{θ + r e : ‖e‖ ≤ 1}`` inside ``{θ : A θ ≤ b}`` (rows of unit length) is the
LP ``max r  s.t.  A θ + r·1 ≤ b, 0 ≤ r ≤ r_max``; restricted to a hyperplane ``a_eqᵀ θ = b_eq``
(a face), the ball lives in the hyperplane and each row's coefficient of ``r`` is the norm of
its normal projected on the hyperplane. :mod:`mpc.mpqp` solves thousands of these (one per
candidate facet), so their per-call overhead dominates the offline time. :class:`ChebyshevLP`
solves them with DAQP (dense dual active set; with a zero Hessian and ``eps_prox > 0`` it runs
proximal-point iterations that end at the exact LP optimum): ≈ 0.1–0.3 ms per call here,
against ≈ 0.5–1.5 ms through one reused ``highspy`` instance and ≈ 3–6 ms through
``scipy.optimize.linprog`` (which validates and converts every call). The radii agree with
HiGHS to 1e-14 on random polytopes. A DAQP exit other than optimal or infeasible is re-solved
with ``highspy`` (or SciPy without it) and counted in :attr:`ChebyshevLP.fallbacks`.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import scipy.optimize

from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

R_MAX = 1e3  # [θ units] cap on the radius: keeps the LP bounded for unbounded sets


class ChebyshevLP:
    """Solver of Chebyshev-ball LPs, reused across calls.

    Parameters
    ----------
    backend : {"daqp", "highspy", "scipy"}
        The first solver tried; ``highspy`` (else SciPy) also serves as the fallback of DAQP.

    Attributes
    ----------
    solves : int
        Number of LPs solved.
    fallbacks : int
        DAQP solves that ended neither optimal nor infeasible, re-solved by the fallback.
    backend : str
        The backend in use.
    """

    def __init__(self, backend: str = "daqp") -> None:
        self.solves = 0
        self.fallbacks = 0
        self._objective: dict[int, tuple[FloatArray, FloatArray]] = {}  # (H = 0, f = −e_r) per n
        self._highs: Any = None
        if backend not in ("daqp", "highspy", "scipy"):
            raise ValueError(f"backend: 'daqp', 'highspy' or 'scipy' expected, got {backend!r}")
        self._daqp: Any = None
        if backend == "daqp":
            import daqp

            self._daqp = daqp
        if backend != "scipy":
            try:
                import highspy
            except ImportError:
                if backend == "highspy":
                    raise ValueError(
                        "backend 'highspy' needs highspy: pip install highspy"
                    ) from None
                _log.debug("highspy unavailable: Chebyshev LPs through scipy.optimize.linprog")
            else:
                self._hs = highspy
                self._highs = highspy.Highs()
                self._highs.setOptionValue("output_flag", False)
                self._highs.setOptionValue("presolve", "off")
                self._highs.setOptionValue("solver", "simplex")
        self.backend = (
            "daqp" if self._daqp is not None else "scipy" if self._highs is None else "highspy"
        )

    def ball(
        self, A: FloatArray, b: FloatArray, eq: tuple[FloatArray, float] | None = None
    ) -> tuple[FloatArray, float]:
        """Centre, shape (n,), and radius of the largest ball in ``{A θ ≤ b}`` (∩ hyperplane).

        Parameters
        ----------
        A : ndarray, shape (m, n)
            Rows of unit length.
        b : ndarray, shape (m,)
        eq : (ndarray of shape (n,), float), optional
            Unit normal ``a_eq`` and offset of the hyperplane ``a_eqᵀ θ = b_eq``.

        Returns
        -------
        centre, radius
            ``(0, 0.0)`` when the set is empty (or the LP fails).
        """
        self.solves += 1
        m, n = A.shape
        if eq is None:
            coef = np.ones(m)
        else:
            coef = np.linalg.norm(A - np.outer(A @ eq[0], eq[0]), axis=1)
        if self._daqp is not None:
            solved = self._ball_daqp(A, b, coef, eq)
            if solved is not None:
                return solved
            self.fallbacks += 1
        if self._highs is None:
            return self._ball_scipy(A, b, coef, eq)
        hs = self._hs
        inf = hs.kHighsInf
        rows = np.hstack([A, coef[:, None]])
        row_lower = np.full(m, -inf)
        row_upper = np.asarray(b, dtype=float)
        if eq is not None:
            rows = np.vstack([rows, np.append(eq[0], 0.0)])
            row_lower = np.append(row_lower, eq[1])
            row_upper = np.append(row_upper, eq[1])
        n_rows = rows.shape[0]
        lp = hs.HighsLp()
        lp.num_col_ = n + 1
        lp.num_row_ = n_rows
        lp.col_cost_ = np.append(np.zeros(n), -1.0)
        lp.col_lower_ = np.append(np.full(n, -inf), 0.0)
        lp.col_upper_ = np.append(np.full(n, inf), R_MAX)
        lp.row_lower_ = row_lower
        lp.row_upper_ = row_upper
        lp.a_matrix_.format_ = hs.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.arange(0, n_rows * (n + 2), n_rows, dtype=np.int32)
        lp.a_matrix_.index_ = np.tile(np.arange(n_rows, dtype=np.int32), n + 1)
        lp.a_matrix_.value_ = np.ascontiguousarray(rows.T).ravel()
        h = self._highs
        h.passModel(lp)
        h.run()
        if h.getModelStatus() != hs.HighsModelStatus.kOptimal:
            return np.zeros(n), 0.0
        x = np.asarray(h.getSolution().col_value)
        return x[:n], float(x[n])

    def facet_balls(
        self, A: FloatArray, b: FloatArray, rows: list[int]
    ) -> list[tuple[FloatArray, float]]:
        """Largest ball in each face ``{θ : A θ ≤ b, a_iᵀ θ = b_i}``, ``i`` in ``rows``.

        The same LPs as ``ball(A without row i, b without b_i, eq=(a_i, b_i))``, built
        without copying the rows out: row ``i`` becomes the equality and, the rows being of
        unit length, each projected norm is ``sqrt(1 − (a_kᵀ a_i)²)`` (one Gram matrix for all).
        """
        m, n = A.shape
        if self._daqp is None or not rows:
            return [self._face_without_daqp(A, b, i) for i in rows]
        cos = A @ A[rows].T  # (m, len(rows))
        coef = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
        base = np.zeros((m + 1, n + 1))
        base[:m, :n] = A
        base[m, n] = 1.0  # 0 ≤ r ≤ R_MAX as a general row
        upper = np.append(b, R_MAX)
        lower_base = np.full(m + 1, -1e30)
        lower_base[m] = 0.0
        sense_base = np.zeros(m + 1, dtype=np.int32)
        out = []
        for col, i in enumerate(rows):
            self.solves += 1
            M = base.copy()
            M[:m, n] = coef[:, col]
            M[i, n] = 0.0
            lower = lower_base.copy()
            lower[i] = b[i]
            sense = sense_base.copy()
            sense[i] = 5  # equality
            solved = self._solve_daqp(M, upper, lower, sense)
            if solved is None:
                self.fallbacks += 1
                self.solves -= 1
                solved = self._face_without_daqp(A, b, i)
            out.append(solved)
        return out

    def _face_without_daqp(self, A: FloatArray, b: FloatArray, i: int) -> tuple[FloatArray, float]:
        keep = np.arange(A.shape[0]) != i
        backend, self._daqp = self._daqp, None
        try:
            return self.ball(A[keep], b[keep], eq=(A[i], float(b[i])))
        finally:
            self._daqp = backend

    def _solve_daqp(
        self, M: FloatArray, upper: FloatArray, lower: FloatArray, sense: np.ndarray
    ) -> tuple[FloatArray, float] | None:
        """max r (the last variable) s.t. lower ≤ M (θ, r) ≤ upper; None if DAQP fails."""
        n = M.shape[1] - 1
        if n not in self._objective:
            f = np.zeros(n + 1)
            f[n] = -1.0
            self._objective[n] = (np.zeros((n + 1, n + 1)), f)
        H, f = self._objective[n]
        x, _, exitflag, _ = self._daqp.solve(H, f, M, upper, lower, sense, eps_prox=1e-2)
        if exitflag == 1:
            x = np.asarray(x)
            return x[:n], float(x[n])
        if exitflag == -1:  # primal infeasible: the set (or the face) is empty
            return np.zeros(n), 0.0
        return None

    def _ball_daqp(
        self, A: FloatArray, b: FloatArray, coef: FloatArray, eq: tuple[FloatArray, float] | None
    ) -> tuple[FloatArray, float] | None:
        m, n = A.shape
        extra = 1 if eq is None else 2
        M = np.zeros((m + extra, n + 1))
        M[:m, :n] = A
        M[:m, n] = coef
        upper = np.empty(m + extra)
        lower = np.full(m + extra, -1e30)
        sense = np.zeros(m + extra, dtype=np.int32)
        upper[:m] = b
        M[m, n] = 1.0  # 0 ≤ r ≤ R_MAX as a general row (DAQP's simple bounds come first)
        upper[m], lower[m] = R_MAX, 0.0
        if eq is not None:
            M[m + 1, :n] = eq[0]
            upper[m + 1] = lower[m + 1] = eq[1]
            sense[m + 1] = 5  # equality
        return self._solve_daqp(M, upper, lower, sense)

    @staticmethod
    def _ball_scipy(
        A: FloatArray, b: FloatArray, coef: FloatArray, eq: tuple[FloatArray, float] | None
    ) -> tuple[FloatArray, float]:
        n = A.shape[1]
        res = scipy.optimize.linprog(
            c=np.append(np.zeros(n), -1.0),
            A_ub=np.hstack([A, coef[:, None]]),
            b_ub=b,
            A_eq=None if eq is None else np.append(eq[0], 0.0)[None, :],
            b_eq=None if eq is None else np.array([eq[1]]),
            bounds=[(None, None)] * n + [(0.0, R_MAX)],
            method="highs",
        )
        if res.status != 0:
            return np.zeros(n), 0.0
        return res.x[:n], float(res.x[n])
