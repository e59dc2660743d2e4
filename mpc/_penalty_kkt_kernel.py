"""Numba kernel of the exact-penalty KKT check (imported only if numba is).

Import it through :func:`mpc.penalty_kkt.kernel`, which falls back to NumPy when numba is
missing. One pass over the rows instead of ~25 NumPy calls: the check runs on every certified
step of the rig loop, where each NumPy call on a 60-row vector costs about a microsecond.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def kkt_residuals(
    H: np.ndarray,
    G: np.ndarray,
    rho: np.ndarray,
    two_sigma: np.ndarray,
    hard: np.ndarray,
    U: np.ndarray,
    q: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    active_tol: float,
) -> tuple[float, float, float, float]:
    """``(stationarity, gradient scale, primal, multiplier)`` as in
    :meth:`mpc.penalty_kkt.PenaltyKKT.check` (same definitions, same order of conditions)."""
    n, m = U.size, y.size
    nonfinite = 0.0  # x·0 is NaN for x = NaN or ±inf: a non-finite plan or multiplier fails
    for j in range(n):
        nonfinite += U[j] * 0.0
    for k in range(m):
        nonfinite += y[k] * 0.0
    if nonfinite != 0.0:
        return np.inf, 1.0, np.inf, np.inf
    gty = np.zeros(n)
    primal = 0.0
    multiplier = 0.0
    for k in range(m):
        yk = y[k]
        r = 0.0
        for j in range(n):
            gkj = G[k, j]
            r += gkj * U[j]
            gty[j] += gkj * yk
        over = r - u[k]
        under = l[k] - r
        at_up = over >= -active_tol
        at_lo = under >= -active_tol
        above = over > active_tol
        below = under > active_tol
        if hard[k]:
            p = max(over, under)
            if p > primal:
                primal = p
            if above or below:
                continue  # counted as primal
            hi = np.inf if at_up else 0.0
            lo = -np.inf if at_lo else 0.0
        else:
            slope_up = rho[k] + two_sigma[k] * max(over, 0.0)
            slope_lo = rho[k] + two_sigma[k] * max(under, 0.0)
            hi = -slope_lo if below else (slope_up if at_up else 0.0)
            lo = slope_up if above else (-slope_lo if at_lo else 0.0)
        bad = max(lo - yk, yk - hi)
        if bad > multiplier:
            multiplier = bad
    stationarity = 0.0
    scale = 1.0
    for i in range(n):
        hu = 0.0
        for j in range(n):
            hu += H[i, j] * U[j]
        s = abs(hu + q[i] + gty[i])
        if s > stationarity:
            stationarity = s
        scale = max(scale, abs(hu), abs(q[i]), abs(gty[i]))
    return stationarity, scale, primal, multiplier
