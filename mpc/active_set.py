"""A primal–dual active-set finish of the condensed exact-penalty QP (σ = 0), from ADMM's guess.

The problem of :mod:`mpc.penalty_kkt` with a linear penalty: ``min ½UᵀHU + qᵀU + Σ ρ_i d_i``
over soft rows and ``l ≤ g_iᵀU ≤ u`` on hard rows. Each row is in one of five states: free
(``y = 0``), held at its upper or lower bound (an equality row, ``y`` free), or, for soft rows,
beyond a bound (``y = ±ρ``, its slope moved into ``q``). For one assignment the plan solves an
equality-constrained QP, with the constant ``H⁻¹`` (``N n_u`` square, factorised once):

.. math::

    (G_A H^{-1} G_Aᵀ) y_A = -G_A H^{-1} (q + G_Fᵀ ρ_F) - b_A, \\qquad
    U = -H^{-1} (q + G_Fᵀ ρ_F + G_Aᵀ y_A).

Rows whose state contradicts the result change it (a violated free row is held at the bound it
crosses, a held row with a wrong-signed multiplier is freed, a held soft row with ``|y| > ρ``
goes beyond its bound, a row beyond its bound that came back is held), a few times: the
primal–dual active-set iteration, which from a good guess ends in one or two solves. Its result
is used only if :class:`mpc.penalty_kkt.PenaltyKKT` passes it, so a wrong final active set
costs time, not accuracy.

Why: on kicked transients of the pendulum-mpc loop the ADMM of the mode QPs
(:mod:`mpc.exact_penalty`) converges slowly (primal residual 0.3 → 0.06 in 25 iterations) and
the slack QP needs its whole budget (400 iterations, up to 3 V off); the sign pattern of ADMM's
multipliers is right long before its values are.
"""

from __future__ import annotations

import numpy as np

from mpc.validation import FloatArray

#: Equality-constrained solves per finish at most.
MAX_CHANGES = 12
#: A row counts as active in ADMM's guess where its multiplier exceeds this fraction of the
#: largest multiplier.
_GUESS_TOL = 1e-9
#: Rounding allowances of the state changes: row values [input units], multipliers (relative).
_R_TOL = 1e-9
_Y_TOL = 1e-12

_FREE, _AT_UP, _AT_LO, _ABOVE, _BELOW = 0, 1, 2, 3, 4


class ActiveSetFinish:
    """Equality-constrained solves of one condensed exact-penalty QP (rows fixed).

    Parameters
    ----------
    H : ndarray, shape (n, n)
        Positive definite Hessian of ``U``.
    G : ndarray, shape (m, n)
        All rows (the same as the KKT check's).
    rho : ndarray, shape (m,)
        ℓ1 weight per row (``inf`` on hard rows).
    """

    def __init__(self, H: FloatArray, G: FloatArray, rho: FloatArray) -> None:
        self._Hinv = np.linalg.inv(H)
        self._G = G
        self._GHinv = G @ self._Hinv  # rows g_iᵀ H⁻¹
        self._rho = rho
        self._soft = np.isfinite(rho)
        self.solves = 0

    def guess(self, r: FloatArray, y: FloatArray, l: FloatArray, u: FloatArray) -> np.ndarray:
        """Row states from an approximate plan's row values ``r`` and total multipliers ``y``."""
        scale = max(1.0, float(np.abs(y).max(initial=0.0)))
        tol = _GUESS_TOL * scale
        state = np.full(r.size, _FREE)
        state[y > tol] = _AT_UP
        state[y < -tol] = _AT_LO
        soft = self._soft
        rho = self._rho
        state[soft & (r > u) & (y >= (1.0 - 1e-6) * rho)] = _ABOVE
        state[soft & (r < l) & (y <= -(1.0 - 1e-6) * rho)] = _BELOW
        return state

    def _badness(
        self, r: FloatArray, y: FloatArray, l: FloatArray, u: FloatArray, state: np.ndarray
    ) -> FloatArray:
        """How far each row is from its state's conditions (rows of unit norm, so a distance
        and a multiplier excess are compared as they enter the stationarity)."""
        rho = np.where(self._soft, self._rho, np.inf)
        free, at_up, at_lo = state == _FREE, state == _AT_UP, state == _AT_LO
        above, below = state == _ABOVE, state == _BELOW
        bad = np.zeros(r.size)
        bad[free] = np.maximum(r - u, l - r)[free]
        bad[at_up] = np.maximum(-y, y - rho)[at_up]
        bad[at_lo] = np.maximum(y, -y - rho)[at_lo]
        bad[above] = (u - r)[above]
        bad[below] = (r - l)[below]
        return bad

    def solve(
        self, q: FloatArray, l: FloatArray, u: FloatArray, state: np.ndarray
    ) -> tuple[FloatArray, FloatArray] | None:
        """Iterate from the row states ``state``; return ``(U, y)`` (total multipliers) of the
        last assignment, or None if a system was singular.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Linear cost.
        l, u : ndarray, shape (m,)
            Row bounds (soft rows: where the penalty starts).
        state : ndarray of int, shape (m,)
            Initial row states (changed in place).
        """
        G, GHinv, Hinv, rho, soft = self._G, self._GHinv, self._Hinv, self._rho, self._soft
        U = y = None
        n_changed = rho.size + 1
        for _ in range(MAX_CHANGES):
            above, below = state == _ABOVE, state == _BELOW
            y = np.zeros(rho.size)
            y[above] = rho[above]
            y[below] = -rho[below]
            q_eff = q + G.T @ y
            active = np.flatnonzero((state == _AT_UP) | (state == _AT_LO))
            if active.size:
                b = np.where(state[active] == _AT_UP, u[active], l[active])
                M = GHinv[active] @ G[active].T
                rhs = -(GHinv[active] @ q_eff) - b
                self.solves += 1
                try:
                    y_a = np.linalg.solve(M, rhs)
                except np.linalg.LinAlgError:
                    return None
                y[active] = y_a
                U = -(Hinv @ (q_eff + G[active].T @ y_a))
            else:
                U = -(Hinv @ q_eff)
            r = G @ U
            y_tol = _Y_TOL * max(1.0, float(np.abs(y).max()))
            new = state.copy()
            at_up, at_lo = state == _AT_UP, state == _AT_LO
            free = state == _FREE
            new[free & (r > u + _R_TOL)] = _AT_UP
            new[free & (r < l - _R_TOL)] = _AT_LO
            new[at_up & (y < -y_tol)] = _FREE
            new[at_lo & (y > y_tol)] = _FREE
            new[at_up & soft & (y > rho + y_tol)] = _ABOVE
            new[at_lo & soft & (y < -rho - y_tol)] = _BELOW
            new[above & (r < u - _R_TOL)] = _AT_UP
            new[below & (r > l + _R_TOL)] = _AT_LO
            changed = np.flatnonzero(new != state)
            if not changed.size:
                break
            if changed.size >= n_changed:
                # Not fewer contradictions than last time: change the worst row only (the
                # all-rows update of the primal–dual iteration can cycle).
                worst = changed[np.argmax(self._badness(r, y, l, u, state)[changed])]
                changed = np.array([worst])
            n_changed = changed.size
            state[changed] = new[changed]
        if U is None or y is None or not np.isfinite(U).all():
            return None
        return U, y
