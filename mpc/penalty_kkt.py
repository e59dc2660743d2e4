"""KKT conditions of the condensed exact-penalty QP: the check that labels a soft plan optimal.

With soft state bounds (σ ≥ 0) the condensed MPC (:mod:`mpc.condensed_qp`) is

.. math::

    \\min_U ½ Uᵀ H U + qᵀ U + Σ_{i ∈ soft} φ_i(g_iᵀ U)
    \\quad \\text{s.t.} \\quad l_i ≤ g_iᵀ U ≤ u_i \\; (i ∈ hard),

with ``φ_i(r) = ρ_i d_i + σ_i d_i²`` and ``d_i = max(0, r − u_i, l_i − r)`` the distance
outside the soft row's bounds. It is convex, so ``U`` is its solution if and only if there are
multipliers ``y`` (OSQP's sign: ``y > 0`` pushes down from an upper bound) with

* stationarity ``H U + q + Gᵀ y = 0``;
* primal feasibility of the hard rows;
* hard rows: ``y_i ≥ 0`` only at the upper bound, ``y_i ≤ 0`` only at the lower one, 0 inside;
* soft rows: ``y_i ∈ ∂φ_i(r_i)``: ``φ'`` (``ρ + 2σ d``) above the upper bound, ``−φ'`` below
  the lower one, ``[0, ρ]`` at the upper bound, ``[−ρ, 0]`` at the lower one, 0 inside.

:mod:`mpc.exact_penalty` solves one *mode* QP (each soft row inside / above / below) and
:class:`mpc.OnlineMPC` the QP with slacks; both give a plan and multipliers, and either can be
wrong while OSQP says "solved": a polish that succeeds on a wrong active set returns an exact
solution of the wrong equality-constrained QP (on a rate-bounded double integrator 2.6e-2 V off,
review S3), and only the signs and sizes of its multipliers or a violated row show it. This
module checks all four conditions on the rows scaled to unit norm in ``U`` (distances in input
units, multipliers per unit of ``U``), with one dual tolerance for stationarity and for the
multipliers' intervals (a multiplier wrong by δ moves the stationarity by δ on a unit row).
"""

from __future__ import annotations

import logging
from types import ModuleType
from typing import NamedTuple

import numpy as np

from mpc._optional_kernel import optional_kernel
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)


def kernel() -> ModuleType | None:
    """The compiled check (:mod:`mpc._penalty_kkt_kernel`), or None without numba."""
    return optional_kernel("mpc._penalty_kkt_kernel", "NumPy KKT check")


#: A row is at a bound within this distance [input units, rows of unit norm in U].
ACTIVE_TOL = 1e-6
#: Stationarity and multiplier intervals hold to this fraction of the gradient scale
#: ``max(1, ‖HU‖∞, ‖q‖∞, ‖Gᵀy‖∞)``.
DUAL_TOL_REL = 1e-6


class PenaltyKKTCheck(NamedTuple):
    """How far a plan and its multipliers are from the exact-penalty KKT conditions.

    Attributes
    ----------
    stationarity : float
        ``‖H U + q + Gᵀ y‖∞`` [cost per unit of U].
    primal : float
        Largest violation of a hard row [input units].
    multiplier : float
        Largest distance of a multiplier from its allowed interval (sign and size by the side
        of its row, ``[0, ρ]`` / ``[−ρ, 0]`` at a soft bound, ``φ'`` beyond it) [cost per unit
        of U].
    dual_tol : float
        The tolerance of ``stationarity`` and ``multiplier`` (:data:`DUAL_TOL_REL` times the
        gradient scale).
    saturated : int
        Rows whose multiplier exceeds the ``limit`` given to :class:`PenaltyKKT` (no part of
        :attr:`passed`: :mod:`mpc.exact_penalty` asks it of a certificate besides).

    A named tuple (immutable, built in a fraction of a frozen dataclass's time: the check runs
    on every certified control step).
    """

    stationarity: float
    primal: float
    multiplier: float
    dual_tol: float
    saturated: int = 0

    @property
    def passed(self) -> bool:
        """All conditions within tolerance (primal within :data:`ACTIVE_TOL`)."""
        return (
            self.stationarity <= self.dual_tol
            and self.primal <= ACTIVE_TOL
            and self.multiplier <= self.dual_tol
        )


class PenaltyKKT:
    """The exact-penalty KKT check of one condensed QP (rows fixed, vectors per call).

    Parameters
    ----------
    H : ndarray, shape (n, n)
        Hessian of the plan ``U`` (``n = N n_u``).
    G : ndarray, shape (m, n)
        All rows, hard and soft, each of unit norm in ``U`` where nonzero.
    rho : ndarray, shape (m,)
        ℓ1 weight per row in the rows' units (``inf`` on hard rows).
    sigma : ndarray, shape (m,)
        Quadratic weight σ per row in the rows' units (0 on hard rows).
    limit : ndarray, shape (m,), optional
        A check also counts the rows with ``|y_i| > limit_i`` (default: none, ``inf``).
    compiled : bool
        Use the numba kernel when numba imports (same result as the NumPy check, tested).
    """

    def __init__(
        self,
        H: FloatArray,
        G: FloatArray,
        rho: FloatArray,
        sigma: FloatArray,
        limit: FloatArray | None = None,
        *,
        compiled: bool = True,
    ) -> None:
        self._H = np.ascontiguousarray(H, dtype=float)
        self._G = np.ascontiguousarray(G, dtype=float)
        compiled_module = kernel() if compiled else None
        self._kernel = compiled_module
        self._GT = np.ascontiguousarray(self._G.T)
        self._rho = rho
        self._two_sigma = 2.0 * sigma
        self._hard = ~np.isfinite(rho)
        self._any_sigma = bool(np.count_nonzero(sigma))
        m, n = self._G.shape
        self._limit = np.full(m, np.inf) if limit is None else np.asarray(limit, dtype=float)
        # The kernel's constant operands in one array (mpc._penalty_kkt_kernel: each argument
        # costs a fraction of a µs to unbox, per call): Gᵀ, Hᵀ, ρ, 2σ, hard flag, limit, tol.
        C = np.zeros((2 * n + 5, max(n, m)))
        C[:n, :m] = self._GT
        C[n : 2 * n, :n] = self._H.T
        C[2 * n, :m] = np.where(self._hard, 0.0, rho)
        C[2 * n + 1, :m] = self._two_sigma
        C[2 * n + 2, :m] = self._hard
        C[2 * n + 3, :m] = self._limit
        C[2 * n + 4, 0] = ACTIVE_TOL
        self._packed = C
        self._kkt = None if compiled_module is None else compiled_module.kkt_residuals
        if self._kernel is not None:
            # Load (or compile) the kernel for these argument types now, at setup: the first
            # call costs ~1 s, which must not land on a control step.
            n, m = self._H.shape[0], self._G.shape[0]
            zeros_n, zeros_m = np.zeros(n), np.zeros(m)
            self.check(zeros_n, zeros_n, zeros_m, zeros_m, zeros_m)

    def check(
        self, U: FloatArray, q: FloatArray, l: FloatArray, u: FloatArray, y: FloatArray
    ) -> PenaltyKKTCheck:
        """Check the plan ``U`` with the row multipliers ``y`` against bounds ``l ≤ G U ≤ u``.

        Parameters
        ----------
        U : ndarray, shape (n,)
            The plan.
        q : ndarray, shape (n,)
            Linear cost.
        l, u : ndarray, shape (m,)
            Row bounds (soft rows: the bounds beyond which the penalty starts).
        y : ndarray, shape (m,)
            Multipliers of the rows (soft rows: the penalty's subgradient).

        Returns
        -------
        PenaltyKKTCheck
        """
        kkt = self._kkt
        if kkt is not None:
            stationarity, scale, primal, multiplier, saturated = kkt(self._packed, U, q, l, u, y)
            return PenaltyKKTCheck(
                stationarity, primal, multiplier, DUAL_TOL_REL * scale, saturated
            )
        if not (np.isfinite(U).all() and np.isfinite(y).all()):
            return PenaltyKKTCheck(np.inf, np.inf, np.inf, DUAL_TOL_REL, y.size)
        HU = self._H @ U
        Gty = self._GT @ y
        stationarity = float(np.abs(HU + q + Gty).max())
        scale = max(1.0, float(np.abs(HU).max()), float(np.abs(q).max()), float(np.abs(Gty).max()))
        r = self._G @ U
        over = r - u  # > 0: beyond the upper bound
        under = l - r
        at_up, at_lo = over >= -ACTIVE_TOL, under >= -ACTIVE_TOL
        above, below = over > ACTIVE_TOL, under > ACTIVE_TOL
        hard = self._hard
        primal = float(np.maximum(np.maximum(over, under), 0.0)[hard].max(initial=0.0))
        rho = self._rho
        if self._any_sigma:
            slope_up = rho + self._two_sigma * np.maximum(over, 0.0)
            slope_lo = rho + self._two_sigma * np.maximum(under, 0.0)
        else:
            slope_up = slope_lo = rho
        # Allowed interval [lo, hi] of each multiplier (hard rows: slope inf, so beyond a
        # bound the interval is empty, which the primal check reports too).
        hi = np.where(below, -slope_lo, np.where(at_up, slope_up, 0.0))
        lo = np.where(above, slope_up, np.where(at_lo, -slope_lo, 0.0))
        bad = np.maximum(lo - y, y - hi)
        bad[hard & (above | below)] = 0.0  # counted as primal, not as an infinite multiplier
        multiplier = float(max(bad.max(initial=0.0), 0.0))
        saturated = int(np.count_nonzero(np.abs(y) > self._limit))
        return PenaltyKKTCheck(stationarity, primal, multiplier, DUAL_TOL_REL * scale, saturated)
