"""Numba kernel of the exact-penalty KKT check (imported only if numba is).

Import it through :func:`mpc.penalty_kkt.kernel`, which falls back to NumPy when numba is
missing. One pass over the rows instead of ~25 NumPy calls: the check runs on every certified
step of the rig loop, where each NumPy call on a 60-row vector costs about a microsecond.
The products ``G U``, ``H U`` and ``Gᵀ y`` are formed column by column from ``Gᵀ`` and ``Hᵀ``
(contiguous, independent accumulators: the loops vectorise, where a row-by-row dot product
is one serial chain of additions), each sum in the same order as before; rows with
``y_k = 0`` (inactive, most rows of a calm step) add nothing to ``Gᵀ y``.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def kkt_residuals(
    C: np.ndarray,
    U: np.ndarray,
    q: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
) -> tuple[float, float, float, float, int]:
    """``(stationarity, gradient scale, primal, multiplier, saturated)`` as in
    :meth:`mpc.penalty_kkt.PenaltyKKT.check` (same definitions, same order of conditions).

    All constant operands in one C-contiguous array (each argument costs a fraction of a µs to
    unbox per call), of shape ``(2 n + 5, max(n, m))``: rows ``0..n−1`` ``Gᵀ``, rows
    ``n..2n−1`` ``Hᵀ`` (first ``n`` columns), then ρ (0 on hard rows), 2σ, 1.0 on hard rows
    (0.0 on soft ones), the saturation limit of each row, and the active tolerance in
    ``C[2n+4, 0]``. ``saturated`` counts the rows with ``|y_k| >`` their limit.
    """
    n, m = U.size, y.size
    GT = C[:n]
    HT = C[n : 2 * n]
    rows = C[2 * n : 2 * n + 4]
    active_tol = C[2 * n + 4, 0]
    nonfinite = 0.0  # x·0 is NaN for x = NaN or ±inf: a non-finite plan or multiplier fails
    for j in range(n):
        nonfinite += U[j] * 0.0
    for k in range(m):
        nonfinite += y[k] * 0.0
    if nonfinite != 0.0:
        return np.inf, 1.0, np.inf, np.inf, m
    r = np.zeros(m)
    hu = np.zeros(n)
    for j in range(n):
        uj = U[j]
        for k in range(m):
            r[k] += GT[j, k] * uj
        for i in range(n):
            hu[i] += HT[j, i] * uj
    gty = np.zeros(n)
    primal = 0.0
    multiplier = 0.0
    saturated = 0
    for k in range(m):
        yk = y[k]
        if yk != 0.0:
            for j in range(n):
                gty[j] += GT[j, k] * yk
            if abs(yk) > rows[3, k]:
                saturated += 1
        over = r[k] - u[k]
        under = l[k] - r[k]
        at_up = over >= -active_tol
        at_lo = under >= -active_tol
        above = over > active_tol
        below = under > active_tol
        if rows[2, k] != 0.0:  # hard row
            p = max(over, under)
            if p > primal:
                primal = p
            if above or below:
                continue  # counted as primal
            hi = np.inf if at_up else 0.0
            lo = -np.inf if at_lo else 0.0
        else:
            rho, two_sigma = rows[0, k], rows[1, k]
            slope_up = rho + two_sigma * max(over, 0.0)
            slope_lo = rho + two_sigma * max(under, 0.0)
            hi = -slope_lo if below else (slope_up if at_up else 0.0)
            lo = slope_up if above else (-slope_lo if at_lo else 0.0)
        bad = max(lo - yk, yk - hi)
        if bad > multiplier:
            multiplier = bad
    stationarity = 0.0
    scale = 1.0
    for i in range(n):
        s = abs(hu[i] + q[i] + gty[i])
        if s > stationarity:
            stationarity = s
        scale = max(scale, abs(hu[i]), abs(q[i]), abs(gty[i]))
    return stationarity, scale, primal, multiplier, saturated
