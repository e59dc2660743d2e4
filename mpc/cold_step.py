"""The cold-step test of :class:`mpc.OnlineMPC`: is the state far from its one-step prediction?

A soft condensed step is *cold* (the exact dense finish of :mod:`mpc.dense_finish` goes
before ADMM) when there was no accepted plan in the last sample, or when a bounded state with
finite bounds on both sides is off the last sample's one-step prediction
``A x_prev + B u_prev + e`` by more than a fraction of its bound interval (a reset, a kick, a
jump of the estimate). The test runs on every soft condensed step, so the prediction is formed
here, from the last sample's state, command and affine term, in one compiled call
(:mod:`mpc._cold_step_kernel`; NumPy without numba, the same result, tested).
"""

from __future__ import annotations

import logging
from types import ModuleType

import numpy as np

from mpc._optional_kernel import optional_kernel
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)


def kernel() -> ModuleType | None:
    """The compiled test (:mod:`mpc._cold_step_kernel`), or None without numba."""
    return optional_kernel("mpc._cold_step_kernel", "NumPy cold-step test")


class ColdStepTest:
    """Whether a state is off its one-step prediction by more than ``fraction`` of its bound
    interval, on the states bounded on both sides.

    Parameters
    ----------
    A : ndarray, shape (n_x, n_x)
        State matrix of the prediction model.
    B : ndarray, shape (n_x, n_u)
        Input matrix.
    x_min, x_max : ndarray, shape (n_x,)
        State bounds (±inf where unbounded) [state units].
    fraction : float
        The jump, as a fraction of ``x_max − x_min``, beyond which a step is cold.
    compiled : bool
        Use the numba kernel when numba imports.
    """

    def __init__(
        self,
        A: FloatArray,
        B: FloatArray,
        x_min: FloatArray,
        x_max: FloatArray,
        fraction: float,
        *,
        compiled: bool = True,
    ) -> None:
        self._A = np.ascontiguousarray(A, dtype=float)
        self._B = np.ascontiguousarray(B, dtype=float)
        width = np.asarray(x_max, dtype=float) - np.asarray(x_min, dtype=float)
        self._rows = np.flatnonzero(np.isfinite(width)).astype(np.int64)
        self._jump = np.ascontiguousarray(fraction * width[self._rows])
        self._kernel = kernel() if compiled else None
        if self._kernel is not None:  # load (or compile) at setup, not on a control step
            n_x, n_u = self._B.shape
            zx = np.zeros(n_x)
            self.missed(zx, zx, np.zeros(n_u), zx)

    def missed(self, x: FloatArray, x_prev: FloatArray, u_prev: FloatArray, e: FloatArray) -> bool:
        """Whether ``x`` is off ``A x_prev + B u_prev + e`` by more than the jump on a
        two-sided bounded state.

        Parameters
        ----------
        x, x_prev : ndarray, shape (n_x,)
            This sample's state and the last one's [state units].
        u_prev : ndarray, shape (n_u,)
            The last sample's command.
        e : ndarray, shape (n_x,)
            The last sample's affine term of ``x⁺ = A x + B u + e``.
        """
        if self._kernel is not None:
            return bool(
                self._kernel.prediction_missed(
                    x, x_prev, u_prev, e, self._A, self._B, self._rows, self._jump
                )
            )
        rows = self._rows
        pred = self._A[rows] @ x_prev + self._B[rows] @ u_prev + e[rows]
        return bool(np.count_nonzero(np.abs(x[rows] - pred) > self._jump))
