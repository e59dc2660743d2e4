"""Adapter from an MPC (+ observer, + friction feedforward) to the ``Controller`` protocol.

At each sample ``step(t, y)``:

1. ``δy = y − y_op`` (operating-point output of the linearisation);
2. the observer's measurement update gives ``x̂`` and the disturbance estimate ``d̂``
   (without an observer, ``x̂ = C⁻¹ δy`` for a square invertible ``C``);
3. the feedforward ``u_ff`` is evaluated at the estimated absolute velocity
   ``v̂ = (x̂ + x_op)[velocity_state]`` (with an adaptive estimator, the estimate is updated
   first from the tracking error ``r = wᵀ(x_s − x̂)``);
4. with a disturbance-estimating observer, the MPC plans ``δu`` with the known term
   ``e = B_d d̂ + B u_ff`` (the estimated disturbance and the feedforward, so that the MPC does
   not fight the feedforward) and the filter's time update uses ``δu + u_ff`` (what the actuator
   receives); without one, the feedforward is assumed to cancel the friction: the MPC plans on
   the friction-free model and a plain filter predicts with ``δu``;
5. the reference is ``r(t) − r_op``;
6. the command is ``u = u_op + δu + u_ff`` in rig units, always finite.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from mpc.adaptive import AdaptiveFrictionEstimator
from mpc.errors import InvalidParameter, NonFiniteInput
from mpc.friction_ff import FrictionFeedforward
from mpc.observer import DisturbanceKalmanFilter
from mpc.spec import MPCSpec
from mpc.target import SteadyState
from mpc.validation import FloatArray, as_vector

_log = logging.getLogger(__name__)

Reference = Callable[[float], object]


class MPCLaw(Protocol):
    """What :class:`MPCController` needs from :class:`mpc.OnlineMPC` / :class:`mpc.ExplicitMPC`."""

    @property
    def sample_time(self) -> float: ...

    @property
    def n_x(self) -> int: ...

    @property
    def n_u(self) -> int: ...

    @property
    def n_r(self) -> int: ...

    def step(
        self,
        x: object,
        reference: object | None = None,
        *,
        u_prev: object | None = None,
        disturbance: object | None = None,
        affine: object | None = None,
    ) -> FloatArray: ...

    def reset(self) -> None: ...

    @property
    def target(self) -> SteadyState: ...

    #: The problem definition (input bounds used to clip the command with feedforward).
    spec: MPCSpec


class MPCController:
    """An MPC behind ``controllers.Controller``: ``sample_time``, ``reset()``, ``step(t, y)``.

    Parameters
    ----------
    mpc : OnlineMPC or ExplicitMPC
        The law, on deviation coordinates of the linearisation.
    observer : DisturbanceKalmanFilter, optional
        State (and disturbance) estimator on the same model; required unless the model output
        matrix ``C`` (passed as ``output_matrix``) is square and invertible.
    feedforward : FrictionFeedforward, optional
        Friction compensation, in the actuator units of input ``feedforward_input``.
    adaptive : AdaptiveFrictionEstimator, optional
        Updated each sample; use it as the friction model of ``feedforward``.
    reference : float, array_like or callable
        Constant reference or ``r(t)`` for the MPC's tracked outputs (absolute values; the
        operating-point value ``reference_op`` is subtracted).
    reference_op : array_like, optional
        The tracked outputs at the operating point (default 0).
    x_op, u_op, y_op : array_like, optional
        Operating point of the linearisation (state, manipulated inputs, outputs).
    velocity_state : int, optional
        Index of the state whose absolute value is the feedforward's velocity.
    feedforward_input : int
        Which manipulated input receives ``u_ff``.
    error_weights : array_like, shape (n_x,), optional
        ``w`` of the adaptation signal ``r = wᵀ (x_s − x̂)``.
    output_matrix : array_like, optional
        ``C`` to invert when there is no observer.
    name : str

    Raises
    ------
    InvalidParameter
        For inconsistent sample times or dimensions.
    """

    def __init__(
        self,
        mpc: MPCLaw,
        *,
        observer: DisturbanceKalmanFilter | None = None,
        feedforward: FrictionFeedforward | None = None,
        adaptive: AdaptiveFrictionEstimator | None = None,
        reference: object = 0.0,
        reference_op: object | None = None,
        x_op: object | None = None,
        u_op: object | None = None,
        y_op: object | None = None,
        velocity_state: int | None = None,
        feedforward_input: int = 0,
        error_weights: object | None = None,
        output_matrix: object | None = None,
        name: str = "MPCController",
    ) -> None:
        self.mpc = mpc
        self.name = name
        self.sample_time = float(mpc.sample_time)
        n_x, n_u, n_r = mpc.n_x, mpc.n_u, mpc.n_r
        self.observer = observer
        if observer is not None:
            if abs(observer.sample_time - self.sample_time) > 1e-12 * self.sample_time:
                raise InvalidParameter(
                    "observer", f"sample time {self.sample_time} s", observer.sample_time
                )
            if observer.n_x != n_x or observer.n_u != n_u:
                raise InvalidParameter(
                    "observer", f"a filter with n_x={n_x}, n_u={n_u}", (observer.n_x, observer.n_u)
                )
            self.n_outputs = observer.n_y
            self._C_inv = None
        else:
            if output_matrix is None:
                raise InvalidParameter(
                    "observer", "a DisturbanceKalmanFilter, or output_matrix to invert", None
                )
            C = np.atleast_2d(np.asarray(output_matrix, dtype=float))
            if C.shape != (n_x, n_x) or np.linalg.matrix_rank(C) < n_x:
                raise InvalidParameter(
                    "output_matrix", f"a square invertible ({n_x}, {n_x}) matrix", C.shape
                )
            self.n_outputs = n_x
            self._C_inv = np.linalg.inv(C)
        self.x_op = np.zeros(n_x) if x_op is None else as_vector(x_op, n_x, "x_op")
        self.u_op = np.zeros(n_u) if u_op is None else as_vector(u_op, n_u, "u_op")
        self.y_op = (
            np.zeros(self.n_outputs) if y_op is None else as_vector(y_op, self.n_outputs, "y_op")
        )
        self.reference_op = (
            np.zeros(n_r) if reference_op is None else as_vector(reference_op, n_r, "reference_op")
        )
        # A constant reference is subtracted once here, not at every step.
        self._r_constant: FloatArray | None = None
        if callable(reference):
            self._reference: Reference = reference
        else:
            constant = as_vector(reference, n_r, "reference")
            self._reference = lambda t: constant
            self._r_constant = constant - self.reference_op
        self.feedforward = feedforward
        self.adaptive = adaptive
        if (feedforward is not None or adaptive is not None) and velocity_state is None:
            raise InvalidParameter("velocity_state", "a state index for the feedforward", None)
        if velocity_state is not None and not 0 <= velocity_state < n_x:
            raise InvalidParameter("velocity_state", f"an index in 0..{n_x - 1}", velocity_state)
        if not 0 <= feedforward_input < n_u:
            raise InvalidParameter(
                "feedforward_input", f"an index in 0..{n_u - 1}", feedforward_input
            )
        self._offset_free = observer is not None and observer.estimate_disturbance
        self.velocity_state = velocity_state
        self.feedforward_input = feedforward_input
        if adaptive is not None:
            if error_weights is None:
                raise InvalidParameter("error_weights", "w of r = wᵀ(x_s − x̂)", None)
            self.error_weights = as_vector(error_weights, n_x, "error_weights")
        else:
            self.error_weights = np.zeros(n_x)
        # Per-step buffers, so a step allocates little.
        self._u_ff = np.zeros(n_u)
        self._ff_column = (
            None if observer is None else np.ascontiguousarray(observer.B[:, feedforward_input])
        )
        self._affine = np.zeros(n_x)
        # d̂ without a disturbance state: the filter's zeros (n_d,), or none without a filter.
        self._zero_d = np.zeros(
            0 if observer is None or observer.estimate_disturbance else observer.n_d
        )
        self._reset_state()

    def reset(self) -> None:
        """Reset the MPC, the observer (estimate at the operating point) and the adaptation,
        and build what the law builds on first need (:meth:`warm_up`), once.

        A loop that resets its controller before it starts never pays for that build on the
        clock: ``hw_io``'s runner resets before its disarmed warm-up steps and arming.
        """
        self.warm_up()
        self._reset_state()

    def warm_up(self) -> float:
        """Build the law's lazily built parts now (``OnlineMPC.warm_up``: the sparse peer of a
        soft ``"auto"`` MPC); the seconds it took, 0 when there is nothing left to build."""
        warm_up = getattr(self.mpc, "warm_up", None)
        return float(warm_up()) if callable(warm_up) else 0.0

    def _reset_state(self) -> None:
        self.mpc.reset()
        if self.observer is not None:
            self.observer.reset()
        if self.adaptive is not None:
            self.adaptive.reset()
        self.last_feedforward = 0.0
        self.last_disturbance = np.zeros(0)

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Command [rig input units] for the measurement ``y`` [rig output units] at ``t`` [s]."""
        yv = np.asarray(y, dtype=float).reshape(-1)
        if yv.shape != self.y_op.shape:
            raise InvalidParameter("y", f"shape ({self.n_outputs},)", np.shape(y))
        # On a few Python floats this is ~7x faster than np.isfinite(yv).all().
        if not all(map(math.isfinite, yv.tolist())):
            raise NonFiniteInput("y", yv)
        dy = yv - self.y_op
        observer = self.observer
        if observer is not None:
            z = observer.correct_in_place(dy)  # the filter's buffer, (x̂, d̂)
            x_hat = z[: observer.n_x]
            d_hat = z[observer.n_x :] if observer.estimate_disturbance else self._zero_d
        else:
            assert self._C_inv is not None
            x_hat, d_hat = self._C_inv @ dy, self._zero_d
        if self._r_constant is not None:
            r = self._r_constant
        else:
            r = np.asarray(self._reference(t), dtype=float).reshape(-1) - self.reference_op
        u_ff_vec = self._u_ff
        u_ff = 0.0
        if self.velocity_state is not None:
            v_hat = float(x_hat[self.velocity_state] + self.x_op[self.velocity_state])
            if self.adaptive is not None:
                x_s = self.mpc.target.x_s
                signal = float(self.error_weights @ (x_s - x_hat))
                self.adaptive.update(t, v=v_hat, r=signal, dt=self.sample_time)
            if self.feedforward is not None:
                u_ff = float(self.feedforward.command(v_hat, t))
        u_ff_vec[self.feedforward_input] = u_ff
        # The MPC keeps δu within the input bounds; the feedforward on top must not push the
        # command past them (the actuator would saturate and the filter would learn the
        # saturation as friction), so the sum is clipped to the same bounds.
        lo, hi = self.mpc.spec.u_min, self.mpc.spec.u_max
        if self._offset_free:
            # d̂ estimates the whole input disturbance (friction); the MPC sees what the
            # feedforward leaves of it, and the filter predicts with what the actuator gets.
            # e = B_d d̂ + B u_ff, with u_ff non-zero only in the feedforward input's column.
            assert observer is not None and self._ff_column is not None
            affine = np.dot(observer.B_d, d_hat, out=self._affine)
            if u_ff != 0.0:
                affine += self._ff_column * u_ff
            du = self.mpc.step(x_hat, r, affine=affine)
            applied = np.minimum(np.maximum(du + u_ff_vec, lo), hi)
            observer.predict(applied)
        else:
            # No disturbance model: the feedforward is assumed to cancel the friction.
            du = self.mpc.step(x_hat, r)
            applied = np.minimum(np.maximum(du + u_ff_vec, lo), hi)
            if observer is not None:
                observer.predict(applied - u_ff_vec)
        self.last_feedforward = u_ff
        self.last_disturbance = d_hat.copy()
        u = self.u_op + applied
        if not all(map(math.isfinite, u.tolist())):  # cannot happen with finite inputs; guard
            _log.error("%s: non-finite command %s replaced by u_op", self.name, u)
            u = self.u_op.copy()
        return u
