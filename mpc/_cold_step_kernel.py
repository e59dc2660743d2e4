"""Numba kernel of the cold-step test (imported only if numba is).

Import it through :func:`mpc.cold_step.kernel`, which falls back to NumPy when numba is
missing. One call instead of the ~8 NumPy calls of the prediction and its comparison, on every
soft condensed step.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def prediction_missed(
    x: np.ndarray,
    x_prev: np.ndarray,
    u_prev: np.ndarray,
    e: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    rows: np.ndarray,
    jump: np.ndarray,
) -> bool:
    """Whether ``|x_i − (A x_prev + B u_prev + e)_i| > jump_k`` for some ``i = rows[k]``
    (as :meth:`mpc.cold_step.ColdStepTest.missed`; NaN compares as not missed)."""
    for k in range(rows.size):
        i = rows[k]
        pred = e[i]
        for j in range(x_prev.size):
            pred += A[i, j] * x_prev[j]
        for j in range(u_prev.size):
            pred += B[i, j] * u_prev[j]
        if abs(x[i] - pred) > jump[k]:
            return True
    return False
