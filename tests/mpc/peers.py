"""Independent peers for the MPC tests: a cvxpy+Clarabel formulation, DAQP, and a rollout cost.

The cvxpy peer writes the MPC problem directly from its definition (states as variables, one
constraint per line of the maths), sharing no code with :mod:`mpc.qp_builder`.
"""

from __future__ import annotations

import numpy as np

from mpc.condensed import condense
from mpc.spec import MPCSpec


def rollout_cost(
    spec: MPCSpec, x0: np.ndarray, U: np.ndarray, x_s: np.ndarray, u_s: np.ndarray
) -> float:
    """MPC cost of the input sequence ``U`` (N, n_u) from ``x0`` by simulating the model."""
    x = np.asarray(x0, dtype=float)
    cost = 0.0
    for u in np.asarray(U, dtype=float).reshape(spec.horizon, spec.n_u):
        dx = x - x_s
        du = u - u_s - spec.input_target_gain @ dx  # the moving input target (mpc.spec)
        cost += dx @ spec.Q @ dx + du @ spec.R @ du
        x = spec.A @ x + spec.B @ u
    dx = x - x_s
    return float(cost + dx @ spec.P_N @ dx)


def soft_objective(
    spec: MPCSpec, x0: np.ndarray, U: np.ndarray, x_s: np.ndarray, u_s: np.ndarray
) -> float:
    """The soft MPC objective of ``U`` by simulation: :func:`rollout_cost` plus the penalty
    ``ρ d + σ d²`` of each bounded state's distance ``d`` outside its bounds."""
    X = [np.asarray(x0, dtype=float)]
    for u in np.asarray(U, dtype=float).reshape(spec.horizon, spec.n_u):
        X.append(spec.A @ X[-1] + spec.B @ u)
    J = spec.bounded_states
    Xb = np.array(X[1:])[:, J]
    d = np.maximum(0.0, np.maximum(Xb - spec.x_max[J], spec.x_min[J] - Xb))
    penalty = float(np.sum(d * spec.soft_penalty[J]) + spec.soft_quadratic * np.sum(d**2))
    return rollout_cost(spec, x0, U, x_s, u_s) + penalty


def cvxpy_peer(
    spec: MPCSpec,
    x0: np.ndarray,
    *,
    u_prev: np.ndarray | None = None,
    x_s: np.ndarray | None = None,
    u_s: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """Solve the MPC problem with cvxpy + Clarabel at tight tolerances; return (cost, U)."""
    import cvxpy as cp

    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    x_s = np.zeros(n_x) if x_s is None else x_s
    u_s = np.zeros(n_u) if u_s is None else u_s
    x = cp.Variable((N + 1, n_x))
    u = cp.Variable((N, n_u))
    J = spec.bounded_states
    s = cp.Variable((N, J.size), nonneg=True) if spec.uses_slacks else None
    cons = [x[0] == x0]
    cost = 0
    for k in range(N):
        du = u[k] - u_s - spec.input_target_gain @ (x[k] - x_s)
        cost += cp.quad_form(x[k] - x_s, spec.Q) + cp.quad_form(du, spec.R)
        cons.append(x[k + 1] == spec.A @ x[k] + spec.B @ u[k])
        for i in range(n_u):
            if np.isfinite(spec.u_max[i]):
                cons.append(u[k, i] <= spec.u_max[i])
            if np.isfinite(spec.u_min[i]):
                cons.append(u[k, i] >= spec.u_min[i])
            prev = u[k - 1, i] if k else (0.0 if u_prev is None else u_prev[i])
            if np.isfinite(spec.du_max[i]):
                cons.append(u[k, i] - prev <= spec.du_max[i])
            if np.isfinite(spec.du_min[i]):
                cons.append(u[k, i] - prev >= spec.du_min[i])
        for j_pos, j in enumerate(J):
            slack = s[k, j_pos] if s is not None else 0.0
            if np.isfinite(spec.x_max[j]):
                cons.append(x[k + 1, j] <= spec.x_max[j] + slack)
            if np.isfinite(spec.x_min[j]):
                cons.append(x[k + 1, j] >= spec.x_min[j] - slack)
    if spec.terminal != "none":
        cost += cp.quad_form(x[N] - x_s, cp.psd_wrap(spec.P_N))
    if s is not None:
        cost += cp.sum(s @ spec.soft_penalty[J]) + spec.soft_quadratic * cp.sum_squares(s)
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return float(prob.value), np.asarray(u.value)


def daqp_peer(
    spec: MPCSpec,
    x0: np.ndarray,
    *,
    u_prev: np.ndarray | None = None,
    reference: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """Solve the condensed problem with DAQP (dual active set, exact); return (cost, U)."""
    import daqp

    cqp = condense(spec)
    theta = cqp.theta(x0, u_prev, reference)
    f = cqp.F @ theta
    b = cqp.w + cqp.S @ theta
    U, _, exitflag, _ = daqp.solve(
        np.ascontiguousarray(cqp.H),
        f,
        np.ascontiguousarray(cqp.G),
        b,
        np.full(b.size, -1e30),
    )
    assert exitflag == 1, f"DAQP exit flag {exitflag}"
    return cqp.cost(U, theta), np.asarray(U).reshape(spec.horizon, spec.n_u)
