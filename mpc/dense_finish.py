"""An exact dense finish of the condensed soft QP (DAQP), for solves ADMM leaves unfinished.

With soft state bounds the condensed QP of :mod:`mpc.condensed_qp` (inputs ``U`` and slacks
``s``, linear slack cost ρ, σ = 0 in the usual case) is nearly a linear program in ``s``:
every slack's ``s ≥ 0`` row carries a multiplier ρ large against the Hessian of ``U``, and the
slack block of the Hessian is zero (σ = 0) or small. ADMM identifies the command early but its
residuals fall slowly on such degenerate ℓ1 problems, whatever OSQP's ``rho``, scaling or
relaxation: on a double integrator (dt = 0.1 s, N = 15, ρ = 50, |u| ≤ 1, |Δu| ≤ 0.3,
|v| ≤ 0.5 soft) from a state 1e-3 m/s beyond the velocity bound, 20 of 24 combinations of
``alpha ∈ {1, 1.6}``, ``adaptive_rho_interval ∈ {0, 10, 25}``, ``scaling ∈ {0, 10}``,
``rho ∈ {0.1, 1}`` stop at 20 000 iterations at eps 1e-6 with the command already within
1e-4 of the optimum; the mode QPs and the active-set finish of :mod:`mpc.exact_penalty` start
from a wrong sign pattern on cold states (7–10 of 20 random states fell back at the
400-iteration budget).

DAQP (a dense dual active-set solver, exact to rounding when it ends optimal) solves the same
QP in ~0.2 ms at that size (30 variables, 75 rows), with proximal-point iterations
(``eps_prox``) for the semidefinite slack block. Its plan is used only when the exact-penalty
KKT check (:mod:`mpc.penalty_kkt`) passes it with DAQP's multipliers, so a wrong answer costs
time, never accuracy. :class:`mpc.OnlineMPC` runs it on cold steps (no accepted plan in the
last sample, or a bounded state off its one-step prediction by more than
:data:`mpc.online.COLD_JUMP_FRACTION` of its bound interval) after the hard attempt and before
any ADMM iteration, and otherwise when the soft ADMM solve ends not OPTIMAL. On the review
problem's 50 cold states (``frictionlab bench mpc``, ``cold_soft_states``): 0 fallbacks and
|Δu| ≤ 2e-11 against cvxpy + Clarabel, where the condensed ADMM route fell back on 33 and the
sparse form falls back on 10 (28 more inaccurate, up to 0.6 off).

With ``time_limit_s`` the cold route is off, and the finish after ADMM gets only the time the
earlier attempts left (none left: not run) as DAQP's own ``time_limit``. DAQP reads its clock
between iterations, so it stops after the limit, not at it: on a 60-variable, 150-row random QP
that takes 110 iterations (~1 ms), a 1e-7 s limit stopped it after 32 iterations, ~0.4 ms
(setup, a dense factorisation of the Hessian, is not interruptible). A finish that hits the
limit gives no plan and says so (:attr:`DenseSoftFinish.last_time_limited`); the step is then
reported TIME_LIMIT unless ADMM's inaccurate plan is usable (:meth:`mpc.OnlineMPC.step`).
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.sparse as sp

from mpc.errors import InvalidParameter
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

#: DAQP's proximal weight: needed for the zero slack block of the Hessian (σ = 0); 1e-4–1e-2
#: all solved the 20 cold states of the double-integrator review problem.
EPS_PROX = 1e-3
#: Stop of its outer proximal iterations (the change of the iterate).
ETA_PROX = 1e-12
#: DAQP's exit flag of a solve stopped by its ``time_limit`` (DAQP_EXIT_TIMELIMIT in daqp's C
#: header ``constants.h``); 1 is optimal.
EXIT_TIME_LIMIT = -7


class DenseSoftFinish:
    """DAQP on one condensed soft QP ``min ½zᵀPz + qᵀz, l ≤ Az ≤ u`` (matrices fixed).

    Parameters
    ----------
    P : sparse matrix, shape (n, n)
        Upper triangle of the Hessian (OSQP's format) or the full symmetric matrix.
    A : sparse matrix, shape (m, n)
        The constraint rows.
    """

    def __init__(self, P: sp.spmatrix | sp.sparray, A: sp.spmatrix | sp.sparray) -> None:
        import daqp

        self._daqp = daqp
        upper = sp.triu(sp.csc_matrix(P)).toarray()
        self._H = np.ascontiguousarray(upper + np.triu(upper, 1).T)
        self._A = np.ascontiguousarray(sp.csc_matrix(A).toarray())
        self._sense = np.zeros(self._A.shape[0], dtype=np.int32)
        self.solves = 0
        self.last_time_s = 0.0
        #: Whether the last :meth:`solve` stopped at its time limit.
        self.last_time_limited = False

    @property
    def hessian(self) -> FloatArray:
        """The full symmetric Hessian, shape (n, n)."""
        return self._H

    def update_hessian(self, P: sp.spmatrix | sp.sparray) -> None:
        """A new Hessian (same sparsity as OSQP's upper triangle)."""
        upper = sp.triu(sp.csc_matrix(P)).toarray()
        self._H = np.ascontiguousarray(upper + np.triu(upper, 1).T)

    def solve(
        self, q: FloatArray, l: FloatArray, u: FloatArray, *, time_limit_s: float | None = None
    ) -> tuple[FloatArray, FloatArray] | None:
        """The QP's solution ``z`` (shape (n,)) and row multipliers ``y`` (shape (m,), OSQP's
        sign: positive at an upper bound), or None unless DAQP ends optimal with finite values.

        Parameters
        ----------
        q : ndarray, shape (n,)
        l, u : ndarray, shape (m,)
            May hold OSQP's infinity (1e30), which DAQP also reads as unbounded.
        time_limit_s : float, optional
            DAQP's time budget [s] (> 0; None: none). A solve it stops returns None and sets
            :attr:`last_time_limited`.
        """
        if time_limit_s is not None and not time_limit_s > 0.0:
            raise InvalidParameter("time_limit_s", "None or a time > 0 [s]", time_limit_s)
        self.solves += 1
        t0 = time.perf_counter()
        try:
            z, _, exitflag, info = self._daqp.solve(
                self._H, np.array(q, dtype=float), self._A, np.array(u, dtype=float),
                np.array(l, dtype=float), self._sense, eps_prox=EPS_PROX, eta_prox=ETA_PROX,
                time_limit=0.0 if time_limit_s is None else float(time_limit_s),
            )  # fmt: skip
        finally:
            self.last_time_s = time.perf_counter() - t0
        self.last_time_limited = exitflag == EXIT_TIME_LIMIT
        if exitflag != 1:
            _log.debug("dense finish: DAQP exit flag %s", exitflag)
            return None
        z = np.asarray(z, dtype=float)
        y = np.asarray(info["lam"], dtype=float)
        if not (np.isfinite(z).all() and np.isfinite(y).all()):
            return None
        return z, y
