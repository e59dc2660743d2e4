"""Steady-state Kalman filter with an input-disturbance state, for offset-free MPC.

Friction (and any slowly varying force at the actuator) is modelled as a constant input
disturbance ``d`` [input units]:

.. math::

    \\begin{bmatrix} x \\\\ d \\end{bmatrix}^+ =
    \\begin{bmatrix} A & B \\\\ 0 & I \\end{bmatrix}
    \\begin{bmatrix} x \\\\ d \\end{bmatrix} + \\begin{bmatrix} B \\\\ 0 \\end{bmatrix} u + w,
    \\qquad y = C x + v,

with ``cov(w) = blkdiag(W_x, W_d)`` and ``cov(v) = V``. The augmented pair is detectable iff
``(A, C)`` is and ``rank [[A − I, B_d], [C, 0]] = n_x + n_d`` (no input direction invisible at
steady state); :class:`NotDetectable` is raised otherwise. The filter runs in current-estimator
form: :meth:`DisturbanceKalmanFilter.correct` with ``y_k``, then
:meth:`DisturbanceKalmanFilter.predict` with the input applied over the next sample.

The gain is the steady-state one, so each update is one small matrix product on a stacked
workspace, with no allocation: ``ẑ_k|k = [I − L C_a, L] [ẑ_k|k−1; y_k]`` and
``ẑ_k+1|k = [A_a, B_a] [ẑ_k|k; u_k]`` (equal to the textbook
``ẑ + L (y − C_a ẑ)`` up to rounding, ≤ 1e-12 on a recorded closed loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from mpc.errors import DimensionMismatch, InvalidParameter, NonFiniteInput, NotDetectable
from mpc.validation import FloatArray, as_vector, discrete_model, shape_of, symmetric_psd


@dataclass(frozen=True)
class StateEstimate:
    """A filtered estimate.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        State estimate (model units).
    d : ndarray, shape (n_d,)
        Disturbance estimate [units of the disturbance inputs] (zeros without a disturbance
        state); it enters the model as ``B_d d``.
    """

    x: FloatArray
    d: FloatArray


def _indices(value: object | None, n: int, argument: str) -> np.ndarray:
    if value is None:
        return np.arange(n)
    idx = np.atleast_1d(np.asarray(value, dtype=int))
    if idx.ndim != 1 or idx.size == 0 or np.any(idx < 0) or np.any(idx >= n):
        raise InvalidParameter(argument, f"indices in 0..{n - 1}", value)
    return idx


def unobservable_unstable_modes(A: FloatArray, C: FloatArray, *, tol: float = 1e-9) -> np.ndarray:
    """Eigenvalues λ of ``A`` with ``|λ| ≥ 1`` failing ``rank [A − λI; C] = n`` (PBH)."""
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-9:
            continue
        s = np.linalg.svd(np.vstack([A - lam * np.eye(n), C]), compute_uv=False)
        if s[-1] <= tol * max(1.0, s[0]):
            bad.append(lam)
    return np.array(bad)


class DisturbanceKalmanFilter:
    """Steady-state Kalman filter on the model augmented with an input disturbance.

    Parameters
    ----------
    model : control.StateSpace
        Discrete-time model (``dt > 0``) with ``D = 0`` on the manipulated inputs.
    process_noise : array_like
        ``W_x`` (n_x × n_x, diagonal vector or scalar) [state units²].
    measurement_noise : array_like
        ``V`` (n_y × n_y) [output units²], positive definite.
    disturbance_noise : array_like
        ``W_d`` (n_u × n_u) [input units²]: how fast ``d`` may drift. Larger is faster.
    estimate_disturbance : bool
        False gives a plain Kalman filter (``d ≡ 0``).
    control_inputs : sequence of int, optional
        Manipulated model inputs (as in :class:`mpc.OnlineMPC`).
    disturbance_inputs : sequence of int, optional
        Model inputs whose columns ``B_d`` carry the disturbance (default: the manipulated
        inputs, i.e. an input disturbance). E.g. a rig's ``F_d`` column for a force on an
        unactuated body; the prediction term is then ``e = B_d d̂``.

    Raises
    ------
    NotDiscreteTime, DimensionMismatch, InvalidParameter, NotDetectable

    Examples
    --------
    >>> import control, numpy as np
    >>> sys = control.ss([[0.9]], [[0.1]], [[1.0]], [[0.0]], 0.1)
    >>> kf = DisturbanceKalmanFilter(sys, 1e-6, 1e-4, disturbance_noise=1e-3)
    >>> # A plant at rest at y = 5 under u = 4.5 needs d = 0.5: 0.1·5 = 0.1·(4.5 + d).
    >>> for _ in range(300):
    ...     est = kf.correct(np.array([5.0]))
    ...     kf.predict(np.array([4.5]))
    >>> round(float(est.d[0]), 3)
    0.5
    """

    def __init__(
        self,
        model: control.StateSpace,
        process_noise: object,
        measurement_noise: object,
        *,
        disturbance_noise: object = 1e-4,
        estimate_disturbance: bool = True,
        control_inputs: object | None = None,
        disturbance_inputs: object | None = None,
    ) -> None:
        A, B_all, C, D_all, dt = discrete_model(model)
        n_in = B_all.shape[1]
        inputs = _indices(control_inputs, n_in, "control_inputs")
        B, D = B_all[:, inputs], D_all[:, inputs]
        dist = (
            inputs
            if disturbance_inputs is None
            else _indices(disturbance_inputs, n_in, "disturbance_inputs")
        )
        self.B = B
        self.B_d = B_all[:, dist]
        if np.any(D != 0):
            raise InvalidParameter(
                "model.D", "zero on the manipulated inputs (no direct feedthrough)", D.tolist()
            )
        n_x, n_u, n_y = A.shape[0], B.shape[1], C.shape[0]
        n_d = self.B_d.shape[1]
        self.sample_time = dt
        self.n_x, self.n_u, self.n_y, self.n_d = n_x, n_u, n_y, n_d
        self.estimate_disturbance = bool(estimate_disturbance)
        W_x = symmetric_psd(process_noise, n_x, "process_noise", definite=False)
        V = symmetric_psd(measurement_noise, n_y, "measurement_noise", definite=True)
        if self.estimate_disturbance:
            W_d = symmetric_psd(disturbance_noise, n_d, "disturbance_noise", definite=True)
            self.A_a = np.block([[A, self.B_d], [np.zeros((n_d, n_x)), np.eye(n_d)]])
            self.B_a = np.vstack([B, np.zeros((n_d, n_u))])
            self.C_a = np.hstack([C, np.zeros((n_y, n_d))])
            W = scipy.linalg.block_diag(W_x, W_d)
            detail = "the input-disturbance augmented model (A_a, C_a)"
        else:
            self.A_a, self.B_a, self.C_a, W = A, B, C, W_x
            detail = "the model (A, C)"
        bad = unobservable_unstable_modes(self.A_a, self.C_a)
        if bad.size:
            raise NotDetectable(bad, detail)
        # Filter DARE (dual of the control DARE): P is the a-priori error covariance.
        P = scipy.linalg.solve_discrete_are(self.A_a.T, self.C_a.T, W, V)
        self.P_prior = 0.5 * (P + P.T)
        S = self.C_a @ self.P_prior @ self.C_a.T + V
        self.L = np.linalg.solve(S, self.C_a @ self.P_prior).T  # (n_a, n_y)
        n_a = self.A_a.shape[0]
        # Fused updates on stacked workspaces (see the module docstring): the a-priori estimate
        # lives in _w_prior[:n_a] with y_k behind it, the filtered one in _w_post[:n_a] with u_k.
        self._correct_gain = np.hstack([np.eye(n_a) - self.L @ self.C_a, self.L])
        self._predict_gain = np.hstack([self.A_a, self.B_a])
        self._w_prior = np.zeros(n_a + n_y)
        self._w_post = np.zeros(n_a + n_u)
        self._z_prior = self._w_prior[:n_a]
        self._z_post = self._w_post[:n_a]
        self._y_slot = self._w_prior[n_a:]
        self._u_slot = self._w_post[n_a:]
        self._zeros_y = np.zeros(n_y)
        self._zeros_u = np.zeros(n_u)
        self.reset()

    @property
    def n_augmented(self) -> int:
        """Length of the filter state (x, d)."""
        return int(self.A_a.shape[0])

    def reset(self, x0: object | None = None, d0: object | None = None) -> None:
        """Set the a-priori estimate (default zeros)."""
        z = np.zeros(self.n_augmented)
        if x0 is not None:
            z[: self.n_x] = as_vector(x0, self.n_x, "x0")
        if d0 is not None:
            if not self.estimate_disturbance:
                raise InvalidParameter("d0", "None (the filter has no disturbance state)", d0)
            z[self.n_x :] = as_vector(d0, self.n_d, "d0")
        self._z_prior[:] = z
        self._z_post[:] = z

    def correct(self, y: object) -> StateEstimate:
        """Measurement update with ``y_k`` (output deviations); returns the filtered estimate."""
        self.correct_in_place(y)
        return self.estimate

    def correct_in_place(self, y: object) -> FloatArray:
        """Measurement update with ``y_k``; returns the filter's own ``(x̂, d̂)`` buffer.

        The allocation-free form of :meth:`correct` for a control loop: the returned array,
        shape ``(n_x + n_d,)`` (``(n_x,)`` without a disturbance state), is overwritten by the
        next update, so copy what must outlive it.

        Raises
        ------
        DimensionMismatch, NonFiniteInput
            For a ``y`` of the wrong shape or with a NaN/inf entry.
        """
        yv = np.asarray(y, dtype=float).reshape(-1)
        if yv.shape != self._zeros_y.shape:
            raise DimensionMismatch("y", (self.n_y,), shape_of(y))
        # On a few Python floats this is ~7x faster than np.isfinite(yv).all().
        if not all(map(math.isfinite, yv.tolist())):
            raise NonFiniteInput("y", yv)
        self._y_slot[:] = yv
        np.dot(self._correct_gain, self._w_prior, out=self._z_post)
        return self._z_post

    def predict(self, u: object) -> None:
        """Time update with the input ``u`` applied over the coming sample (model units)."""
        uv = np.asarray(u, dtype=float).reshape(-1)
        if uv.shape != self._zeros_u.shape:
            raise DimensionMismatch("u", (self.n_u,), shape_of(u))
        if not all(map(math.isfinite, uv.tolist())):
            raise NonFiniteInput("u", uv)
        self._u_slot[:] = uv
        np.dot(self._predict_gain, self._w_post, out=self._z_prior)

    @property
    def estimate(self) -> StateEstimate:
        """The latest filtered estimate."""
        z = self._z_post
        d = z[self.n_x :].copy() if self.estimate_disturbance else np.zeros(self.n_d)
        return StateEstimate(x=z[: self.n_x].copy(), d=d)

    def error_dynamics_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the estimation-error dynamics ``(I − L C_a) A_a`` (all |λ| < 1)."""
        n = self.n_augmented
        return np.linalg.eigvals((np.eye(n) - self.L @ self.C_a) @ self.A_a)
