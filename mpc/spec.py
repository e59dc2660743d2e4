"""The MPC problem definition shared by the online, explicit and condensed formulations.

The finite-horizon problem solved at every sample, for the state ``x`` [model units], the
steady-state target ``(x_s, u_s)`` and the previous input ``u_prev``:

.. math::

    \\min_{x, u, s}\\; \\sum_{k=0}^{N-1} \\big(‖x_k − x_s‖_Q^2
        + ‖u_k − u_s − M (x_k − x_s)‖_R^2\\big)
        + ‖x_N − x_s‖_{P_N}^2 + \\sum_{k=1}^{N} \\big(ρᵀ s_k + σ‖s_k‖^2\\big)

subject to ``x_0 = x``, ``x_{k+1} = A x_k + B u_k + e`` (``e`` a known affine term, e.g. an
estimated input disturbance ``B d̂``), ``u_min ≤ u_k ≤ u_max``,
``du_min ≤ u_k − u_{k−1} ≤ du_max`` (``u_{−1} = u_prev``) and, for ``k = 1..N``, the state bounds
``x_min − s_k ≤ x_k ≤ x_max + s_k`` with ``s_k ≥ 0`` (soft: exact ℓ1 penalty ``ρ``, so the QP is
feasible from every state) or with ``s_k = 0`` (hard). Only states with a finite bound get a row
and a slack. ``P_N`` is the DARE solution (``terminal="dare"``), zero (``"none"``) or a given
matrix.

``M`` (``input_target_gain``, default 0) moves the input target along the prediction: the
input is pulled toward ``u_s + M (x_k − x_s)`` instead of the constant ``u_s``. With an
exosystem ``w`` in the state (``x = (x_p, w)``, ``w⁺ = S w``) and the regulator equations
``Π S = A Π + B Γ + E``, ``M = [0, Γ]`` makes the input cost ``‖u_k − Γ w_k‖²_R``: the
steady input that keeps the plant on the manifold ``x_p = Π w`` is not penalised (with
``M = 0`` the cost pulls ``u`` toward 0 and leaves a residual). Expanded, the stage cost is
``[dx; du]ᵀ W [dx; du]`` with ``W = [[Q + MᵀRM, −MᵀR], [−RM, R]] ⪰ 0`` (a cross term).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import control
import numpy as np

from mpc.errors import InfeasibleConstraints, InvalidParameter, NotStabilizable
from mpc.lqr import LQRSolution, solve_lqr
from mpc.validation import FloatArray, as_matrix, as_vector, discrete_model, symmetric_psd

TerminalCost = Literal["dare", "none"]
StateConstraintKind = Literal["soft", "hard"]


@dataclass(frozen=True)
class MPCSpec:
    """A validated linear MPC problem (see the module docstring for the maths).

    Build it with :meth:`from_model`; change it with :meth:`replace` (re-validated).

    Attributes
    ----------
    A, B : ndarray, shapes (n_x, n_x), (n_x, n_u)
        Discrete-time prediction model.
    C_r, D_r : ndarray, shapes (n_r, n_x), (n_r, n_u)
        Tracked outputs ``r = C_r x_s + D_r u_s`` of the steady-state target.
    sample_time_s : float
        Model sample time [s].
    horizon : int
        Prediction horizon N (number of inputs).
    Q, R, P_N : ndarray
        Stage state weight, input weight (positive definite), terminal weight.
    u_min, u_max, du_min, du_max : ndarray, shape (n_u,)
        Input and input-rate bounds per sample (±inf where absent).
    x_min, x_max : ndarray, shape (n_x,)
        State bounds (±inf where absent).
    state_constraints : {"soft", "hard"}
    soft_penalty : ndarray, shape (n_x,)
        ℓ1 weight ρ per state; must exceed the constraint multipliers for exactness.
    soft_quadratic : float
        Quadratic slack weight σ ≥ 0 (regularises the slack block).
    terminal : str
        ``"dare"``, ``"none"`` or ``"matrix"`` (how ``P_N`` was obtained).
    lqr : LQRSolution or None
        The DARE solution for ``(A, B, Q, R)`` (with the cross term of ``M``): the fallback
        law (None if not stabilisable and the terminal cost does not need it).
    input_target_gain : ndarray, shape (n_u, n_x)
        ``M`` of the module docstring (zeros: the usual cost).
    """

    A: FloatArray
    B: FloatArray
    C_r: FloatArray
    D_r: FloatArray
    sample_time_s: float
    horizon: int
    Q: FloatArray
    R: FloatArray
    P_N: FloatArray
    u_min: FloatArray
    u_max: FloatArray
    du_min: FloatArray
    du_max: FloatArray
    x_min: FloatArray
    x_max: FloatArray
    state_constraints: StateConstraintKind
    soft_penalty: FloatArray
    soft_quadratic: float
    terminal: str
    lqr: LQRSolution | None
    input_target_gain: FloatArray

    @property
    def n_x(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return int(self.B.shape[1])

    @property
    def n_r(self) -> int:
        """Number of tracked outputs (length of the reference)."""
        return int(self.C_r.shape[0])

    @property
    def bounded_states(self) -> np.ndarray:
        """Indices of the states with at least one finite bound."""
        return np.flatnonzero(np.isfinite(self.x_min) | np.isfinite(self.x_max))

    @property
    def has_input_bounds(self) -> bool:
        """True if some input has a finite bound."""
        return bool(np.any(np.isfinite(self.u_min) | np.isfinite(self.u_max)))

    @property
    def has_rate_bounds(self) -> bool:
        """True if some input has a finite rate bound."""
        return bool(np.any(np.isfinite(self.du_min) | np.isfinite(self.du_max)))

    @property
    def has_input_target_gain(self) -> bool:
        """True if ``M ≠ 0`` (the stage cost has a state–input cross term)."""
        return bool(np.any(self.input_target_gain))

    @property
    def stage_weights(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Q + MᵀRM, −MᵀR, R)``: the blocks of ``W`` (state, state–input, input)."""
        M, R = self.input_target_gain, self.R
        return self.Q + M.T @ R @ M, -M.T @ R, R

    @property
    def uses_slacks(self) -> bool:
        """True if state bounds exist and are soft."""
        return self.state_constraints == "soft" and self.bounded_states.size > 0

    @classmethod
    def from_model(
        cls,
        model: control.StateSpace,
        horizon: int,
        Q: object,
        R: object,
        *,
        terminal: TerminalCost | object = "dare",
        u_min: object = -np.inf,
        u_max: object = np.inf,
        du_min: object = -np.inf,
        du_max: object = np.inf,
        x_min: object = -np.inf,
        x_max: object = np.inf,
        state_constraints: StateConstraintKind = "soft",
        soft_penalty: object = 1e3,
        soft_quadratic: float = 0.0,
        tracked_outputs: object | None = None,
        control_inputs: object | None = None,
        input_target_gain: object | None = None,
    ) -> MPCSpec:
        """Validate the arguments and build the problem.

        Parameters
        ----------
        model : control.StateSpace
            Discrete-time model (``dt > 0``); its inputs beyond ``control_inputs`` (e.g. a rig
            linearisation's disturbance input) are not manipulated.
        horizon : int
            N ≥ 1.
        Q, R : array_like
            Weights: a matrix, a diagonal vector or a scalar.
        terminal : {"dare", "none"} or array_like
            Terminal weight ``P_N``.
        u_min, u_max, du_min, du_max, x_min, x_max : float or array_like
            Bounds (scalars broadcast; ±inf for none). Rate bounds are per sample.
        state_constraints : {"soft", "hard"}
        soft_penalty : float or array_like, shape (n_x,)
            ℓ1 slack weight ρ > 0.
        soft_quadratic : float
            Quadratic slack weight σ ≥ 0.
        tracked_outputs : sequence of int, optional
            Indices of the model outputs the reference sets (default: none, regulation).
        control_inputs : sequence of int, optional
            Indices of the manipulated inputs (default: all).
        input_target_gain : array_like, shape (n_u, n_x), optional
            ``M``: the input target along the prediction is ``u_s + M (x_k − x_s)``
            (module docstring; default 0).

        Raises
        ------
        NotDiscreteTime, DimensionMismatch, NonFiniteInput, InvalidParameter,
        InfeasibleConstraints, NotStabilizable
        """
        A, B_all, C, D_all, dt = discrete_model(model)
        n_inputs_model = B_all.shape[1]
        inputs = (
            np.arange(n_inputs_model)
            if control_inputs is None
            else _indices(control_inputs, n_inputs_model, "control_inputs")
        )
        outputs = (
            np.arange(0)
            if tracked_outputs is None
            else _indices(tracked_outputs, C.shape[0], "tracked_outputs")
        )
        return _build(
            A,
            B_all[:, inputs],
            C[outputs, :],
            D_all[np.ix_(outputs, inputs)],
            dt,
            horizon=horizon,
            Q=Q,
            R=R,
            terminal=terminal,
            u_min=u_min,
            u_max=u_max,
            du_min=du_min,
            du_max=du_max,
            x_min=x_min,
            x_max=x_max,
            state_constraints=state_constraints,
            soft_penalty=soft_penalty,
            soft_quadratic=soft_quadratic,
            input_target_gain=input_target_gain,
        )

    def replace(self, **changes: object) -> MPCSpec:
        """Return a copy with some weights or bounds changed, validated again.

        Accepts ``Q``, ``R``, the six bounds, ``soft_penalty`` and ``soft_quadratic``. When
        ``Q`` or ``R`` change and the terminal cost is ``"dare"`` the DARE is solved again.

        Raises
        ------
        InvalidParameter
            For a name that cannot be changed without a new setup.
        """
        allowed = {"Q", "R", "u_min", "u_max", "du_min", "du_max", "x_min", "x_max"}
        allowed |= {"soft_penalty", "soft_quadratic"}
        unknown = set(changes) - allowed
        if unknown:
            raise InvalidParameter("update()", f"keywords among {sorted(allowed)}", sorted(unknown))
        merged = {name: changes.get(name, getattr(self, name)) for name in sorted(allowed)}
        terminal: object = self.terminal if self.terminal != "matrix" else self.P_N
        return _build(
            self.A,
            self.B,
            self.C_r,
            self.D_r,
            self.sample_time_s,
            horizon=self.horizon,
            terminal=terminal,
            state_constraints=self.state_constraints,
            input_target_gain=self.input_target_gain,
            **merged,
        )


def _build(
    A: FloatArray,
    B: FloatArray,
    C_r: FloatArray,
    D_r: FloatArray,
    dt: float,
    *,
    horizon: int,
    Q: object,
    R: object,
    terminal: object,
    u_min: object,
    u_max: object,
    du_min: object,
    du_max: object,
    x_min: object,
    x_max: object,
    state_constraints: object,
    soft_penalty: object,
    soft_quadratic: object,
    input_target_gain: object | None = None,
) -> MPCSpec:
    n_x, n_u = A.shape[0], B.shape[1]
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise InvalidParameter("horizon", "an integer ≥ 1", horizon)
    if state_constraints not in ("soft", "hard"):
        raise InvalidParameter("state_constraints", "'soft' or 'hard'", state_constraints)
    Qm = symmetric_psd(Q, n_x, "Q", definite=False)
    Rm = symmetric_psd(R, n_u, "R", definite=True)
    bounds = {}
    for name, value, n in (
        ("u_min", u_min, n_u),
        ("u_max", u_max, n_u),
        ("du_min", du_min, n_u),
        ("du_max", du_max, n_u),
        ("x_min", x_min, n_x),
        ("x_max", x_max, n_x),
    ):
        bounds[name] = as_vector(value, n, name, allow_inf=True)
    for lo, hi in (("u_min", "u_max"), ("du_min", "du_max"), ("x_min", "x_max")):
        if np.any(bounds[lo] > bounds[hi]):
            raise InfeasibleConstraints(f"{lo}/{hi}", bounds[lo], bounds[hi])
    if np.any(bounds["du_min"] > 0) or np.any(bounds["du_max"] < 0):
        raise InfeasibleConstraints(
            "du_min/du_max (the rate interval must contain 0)", bounds["du_min"], bounds["du_max"]
        )
    rho = as_vector(soft_penalty, n_x, "soft_penalty")
    if np.any(rho <= 0):
        raise InvalidParameter("soft_penalty", "> 0 in every entry", rho.tolist())
    sigma = float(soft_quadratic)  # type: ignore[arg-type]
    if not np.isfinite(sigma) or sigma < 0:
        raise InvalidParameter("soft_quadratic", "a finite float ≥ 0", soft_quadratic)
    M = (
        np.zeros((n_u, n_x))
        if input_target_gain is None
        else as_matrix(input_target_gain, (n_u, n_x), "input_target_gain")
    )
    lqr, P_N, kind = _terminal(A, B, Qm, Rm, terminal, M)
    return MPCSpec(
        A=A,
        B=B,
        C_r=C_r,
        D_r=D_r,
        sample_time_s=float(dt),
        horizon=int(horizon),
        Q=Qm,
        R=Rm,
        P_N=P_N,
        state_constraints=state_constraints,  # type: ignore[arg-type]
        soft_penalty=rho,
        soft_quadratic=sigma,
        terminal=kind,
        lqr=lqr,
        input_target_gain=M,
        **bounds,
    )


def _indices(value: object, n: int, argument: str) -> np.ndarray:
    idx = np.atleast_1d(np.asarray(value, dtype=int))
    if idx.ndim != 1 or np.any(idx < 0) or np.any(idx >= n) or len(set(idx.tolist())) != idx.size:
        raise InvalidParameter(argument, f"distinct indices in 0..{n - 1}", value)
    return idx


def _terminal(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, terminal: object, M: FloatArray
) -> tuple[LQRSolution | None, FloatArray, str]:
    n_x = A.shape[0]
    lqr: LQRSolution | None
    # The LQR problem of the stage cost ‖dx‖²_Q + ‖du − M dx‖²_R: weights Q + MᵀRM, R and
    # the cross term S = −MᵀR (zero when M = 0).
    Q_lqr, S = Q + M.T @ R @ M, -M.T @ R
    if isinstance(terminal, str):
        if terminal == "dare":
            lqr = solve_lqr(A, B, Q_lqr, R, S=S)
            return lqr, lqr.P, "dare"
        if terminal == "none":
            try:
                lqr = solve_lqr(A, B, Q_lqr, R, S=S)
            except (NotStabilizable, np.linalg.LinAlgError, ValueError):
                lqr = None
            return lqr, np.zeros((n_x, n_x)), "none"
        raise InvalidParameter("terminal", "'dare', 'none' or an (n_x, n_x) matrix", terminal)
    P_N = symmetric_psd(terminal, n_x, "terminal", definite=False)
    try:
        lqr = solve_lqr(A, B, Q_lqr, R, S=S)
    except (NotStabilizable, np.linalg.LinAlgError, ValueError):
        lqr = None
    return lqr, P_N, "matrix"
