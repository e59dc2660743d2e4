"""A discrete LQG (LQR + Kalman filter) design for a rig at an operating point.

Used by the controller registry for the pendulum balancing loop (and any rig whose linearisation
is stabilisable and detectable). The plant's linearisation ``(A, B_u, C)`` about ``(x0, u0)`` is
discretised with zero-order hold at ``T_s``; then

* LQR: :math:`F = (R + B^T P B)^{-1} B^T P A` with :math:`P` the stabilising solution of the
  DARE for ``(A, B, Q, R)``, so :math:`u_k = u_0 - F \\hat x_{k|k}` minimises
  :math:`\\sum_k \\delta x_k^T Q \\delta x_k + \\delta u_k^T R \\delta u_k`;
* Kalman filter on the model augmented with the disturbance inputs as random walks
  (:math:`z = (x, d)`, :math:`A_a = [[A, B_d], [0, I]]`, :math:`C_a = [C, 0]`), *current*
  form (the measurement of sample k is used for the command of sample k): :math:`\\Sigma` the
  DARE solution for ``(A_aᵀ, C_aᵀ, W, V)``, :math:`L = \\Sigma C_a^T (C_a \\Sigma C_a^T + V)^{-1}`.
  A constant friction force is then estimated (offset-free) instead of biasing the unmeasured
  velocity estimate.
* Control :math:`\\delta u = -F_a \\hat z` with :math:`F_a = [F, F_d]`, :math:`F_d = B^+ B_d`
  (cancel the estimated disturbance; 0 without compensation).

The controller, with state :math:`\\hat z_{k|k-1}` and input :math:`\\delta y_k`, is

.. math::

    \\hat z^+ = (A_a - B_a F_a)(I - L C_a)\\,\\hat z + (A_a - B_a F_a) L\\, \\delta y, \\qquad
    \\delta u = -F_a (I - L C_a)\\,\\hat z - F_a L\\, \\delta y,

run by :class:`controllers.LTIController` with ``u = K y`` sign convention and offsets
``y_offset = C x0``, ``u_offset = u0``. Dry friction is not in the linear model (the rig's
``linearize`` leaves it out); it acts as an unmodelled cart-force disturbance, which is what the
process noise ``W`` (through the disturbance input) stands for.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import NDArray

from controllers.lti import LTIController

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LQGDesign:
    """Result of :func:`design_lqg`.

    Attributes
    ----------
    controller : LTIController
        The controller, ready to run.
    F : ndarray, shape (n_u, n_x)
        LQR gain (``δu = −F x̂``).
    L : ndarray, shape (n_x + n_d, n_y)
        Kalman gain of the augmented model (current form).
    closed_loop_poles : ndarray, shape (2 n_x + n_d,)
        Eigenvalues of the sampled closed loop (plant + controller); all inside the unit circle
        for a stabilising design.
    sample_time_s : float
        T_s [s].
    """

    controller: LTIController
    F: FloatArray
    L: FloatArray
    closed_loop_poles: FloatArray
    sample_time_s: float

    @property
    def spectral_radius(self) -> float:
        """Largest closed-loop pole magnitude (< 1 when stable)."""
        return float(np.max(np.abs(self.closed_loop_poles)))


def _psd(value: Any, n: int, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        arr = np.diag(arr)
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be a finite ({n}, {n}) matrix or length-{n} diagonal; got shape {arr.shape}"
        )
    if not np.allclose(arr, arr.T) or np.min(np.linalg.eigvalsh(arr)) < -1e-12:
        raise ValueError(f"{name} must be symmetric positive semidefinite")
    return arr


def design_lqg(
    plant: Any,
    sample_time_s: float,
    *,
    Q: Any,
    R: Any,
    V: Any,
    disturbance_std: float = 1.0,
    state_noise_std: float = 1e-3,
    x0: Any = None,
    u0: Any = None,
    compensate_disturbance: bool = True,
    name: str = "lqg",
) -> LQGDesign:
    """Design a discrete LQG controller for ``plant`` about ``(x0, u0)``.

    Parameters
    ----------
    plant : plants.Rig
        Rig model with ``linearize(x0, u0)``, ``n_states``, ``n_inputs``, ``default_x0``.
    sample_time_s : float
        T_s [s].
    Q : array_like, shape (n_x, n_x) or (n_x,)
        State weight (diagonal if 1-D), SI units of the states squared inverse.
    R : array_like, shape (n_u, n_u) or (n_u,)
        Input weight, positive definite.
    V : array_like, shape (n_y, n_y) or (n_y,)
        Measurement noise covariance (SI units squared), positive definite.
    disturbance_std : float
        Standard deviation of the per-sample change of each disturbance input (random-walk
        model of the cart's friction force [N]).
    state_noise_std : float
        Small white noise on every state, keeping the filter gain well-conditioned.
    x0, u0 : array_like, optional
        Operating point (default ``plant.default_x0`` and zero input).
    compensate_disturbance : bool
        Add the command that cancels the estimated disturbance (friction compensation).
    name : str
        Controller name for logs.

    Raises
    ------
    ValueError
        On badly shaped or indefinite weights, or if the DAREs have no stabilising solution.

    Examples
    --------
    >>> import plants
    >>> d = design_lqg(plants.get_rig("pendulum"), 0.002, Q=[100, 1, 50, 1], R=[0.1],
    ...                V=[1e-6, 1e-8, 1e-4])
    >>> d.spectral_radius < 1.0, d.L.shape
    (True, (5, 3))
    """
    if not (np.isfinite(sample_time_s) and sample_time_s > 0):
        raise ValueError(f"sample_time_s must be > 0; got {sample_time_s!r}")
    n_x, n_u = int(plant.n_states), int(plant.n_inputs)
    x_op = np.asarray(plant.default_x0 if x0 is None else x0, dtype=float).reshape(-1)
    u_op = np.zeros(n_u) if u0 is None else np.asarray(u0, dtype=float).reshape(-1)
    lin: control.StateSpace = plant.linearize(x_op, u_op)
    A_c = np.asarray(lin.A)
    B_all = np.asarray(lin.B)
    C = np.asarray(lin.C)
    n_y = C.shape[0]
    Qm, Rm, Vm = _psd(Q, n_x, "Q"), _psd(R, n_u, "R"), _psd(V, n_y, "V")
    if np.min(np.linalg.eigvalsh(Rm)) <= 0 or np.min(np.linalg.eigvalsh(Vm)) <= 0:
        raise ValueError("R and V must be positive definite")
    A, B_d_all, *_ = scipy.signal.cont2discrete(
        (A_c, B_all, C, np.zeros((n_y, B_all.shape[1]))), sample_time_s, "zoh"
    )
    B = B_d_all[:, :n_u]
    B_w = B_d_all[:, n_u:]
    n_d = B_w.shape[1]
    # Augmented model: the disturbance (dry friction acting on the cart) is a random walk, so a
    # constant friction force is estimated instead of biasing the unmeasured states.
    A_a = np.block([[A, B_w], [np.zeros((n_d, n_x)), np.eye(n_d)]])
    B_a = np.vstack([B, np.zeros((n_d, n_u))])
    C_a = np.hstack([C, np.zeros((n_y, n_d))])
    W_a = np.diag([state_noise_std**2] * n_x + [disturbance_std**2] * n_d)
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Qm, Rm)
        S = scipy.linalg.solve_discrete_are(A_a.T, C_a.T, W_a, Vm)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"no stabilising DARE solution for the LQG design: {exc}") from exc
    F = np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A)
    # Disturbance feedforward: the command that cancels the estimated disturbance (exact when
    # the disturbance enters through the input's channel, as the pendulum's cart force does).
    F_d = np.linalg.lstsq(B, B_w, rcond=None)[0] * (1.0 if compensate_disturbance else 0.0)
    F_a = np.hstack([F, F_d])
    L = S @ C_a.T @ np.linalg.inv(C_a @ S @ C_a.T + Vm)
    I_LC = np.eye(n_x + n_d) - L @ C_a
    ABF = A_a - B_a @ F_a
    K = control.ss(ABF @ I_LC, ABF @ L, -F_a @ I_LC, -F_a @ L, sample_time_s)
    # Closed loop of the sampled plant with the controller: x⁺ = A x + B u, y = C x.
    A_cl = np.block([[A + B @ K.D @ C, B @ K.C], [K.B @ C, K.A]])
    controller = LTIController(K, u_offset=u_op, y_offset=C @ x_op, name=name)
    return LQGDesign(
        controller=controller,
        F=F,
        L=L,
        closed_loop_poles=np.linalg.eigvals(A_cl),
        sample_time_s=float(sample_time_s),
    )
