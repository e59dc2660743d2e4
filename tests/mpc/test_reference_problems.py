"""The MPT3 double-integrator reference problems (shared/reference/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import OnlineMPC, OSQPSettings, SolveStatus, condense
from tests.mpc.models import double_integrator, rate_limited_double_integrator
from tests.mpc.peers import cvxpy_peer, daqp_peer, rollout_cost
from tests.solver_tolerances import tol

# MPT3 double integrator, N = 5, |u| ≤ 1, |x_i| ≤ 5, no terminal penalty, x0 = [4, 0].
MPT3_COST = 32.4898
MPT3_U = np.array([-1.0, -1.0, 0.1393, 0.3361, 0.0])
MPT3_ATOL = 1e-4  # as published (4 decimals)
# The README's rate-limit value, published to tol 1e-8.
MPT3_RATE_COST = 297.280032925402
MPT3_RATE_TOL = 1e-8


def _mpt3(settings: OSQPSettings, **kw: object) -> OnlineMPC:
    return OnlineMPC(
        double_integrator(),
        5,
        np.eye(2),
        1.0,
        terminal="none",
        u_min=-1,
        u_max=1,
        x_min=-5,
        x_max=5,
        settings=settings,
        **kw,
    )


def test_mpt3_double_integrator_hard_tight() -> None:
    mpc = _mpt3(OSQPSettings.tight(), state_constraints="hard")
    sol = mpc.solve(np.array([4.0, 0.0]))
    assert sol.status is SolveStatus.OPTIMAL
    np.testing.assert_allclose(sol.U.ravel(), MPT3_U, atol=MPT3_ATOL)
    assert sol.cost == pytest.approx(MPT3_COST, abs=MPT3_ATOL)
    # Our cost bookkeeping equals the cost of the plan simulated on the model.
    assert sol.cost == pytest.approx(
        rollout_cost(mpc.spec, np.array([4.0, 0.0]), sol.U, np.zeros(2), np.zeros(1)), rel=1e-10
    )


def test_mpt3_double_integrator_default_settings_soft() -> None:
    """The real-time settings and soft bounds give the same first move and cost.

    The tail of the plan is not checked: without a terminal cost the last inputs barely move
    the cost, so OSQP at eps 1e-4 leaves them loose (u_4 ≈ 0.06 instead of 0).
    """
    mpc = _mpt3(OSQPSettings.control(max_iter=4000))
    sol = mpc.solve(np.array([4.0, 0.0]))
    assert sol.status is SolveStatus.OPTIMAL
    assert sol.u[0] == pytest.approx(MPT3_U[0], abs=tol("OSQP_CONTROL", "u0_abs"))
    assert sol.cost == pytest.approx(MPT3_COST, rel=tol("OSQP_CONTROL", "cost_rel"))


def test_mpt3_against_daqp_exact_peer() -> None:
    mpc = _mpt3(OSQPSettings.tight(), state_constraints="hard")
    x0 = np.array([4.0, 0.0])
    cost_daqp, U_daqp = daqp_peer(mpc.spec, x0)
    sol = mpc.solve(x0)
    np.testing.assert_allclose(sol.U, U_daqp, atol=tol("OSQP", "u_abs_tight"))
    assert sol.cost == pytest.approx(cost_daqp, rel=tol("DAQP", "cost_rel"))


def _rate_problem(settings: OSQPSettings) -> OnlineMPC:
    return rate_limited_double_integrator(settings)


def test_rate_limit_variant_against_peers() -> None:
    """N = 20, x0 = [10, 1], u_prev = 0, |u| ≤ 5, |Δu| ≤ 0.5 (Δu of u_0 against u_prev).

    Checked against DAQP and cvxpy + Clarabel at 1e-8 relative. The README's published value
    297.280032925402 is NOT reproduced by this formulation (with the rate bound on u_0 the
    optimum is 507.6113; without it 297.2989): it is the windowed variant of
    :func:`test_rate_limit_reference_value_is_a_windowed_rate_bound`.
    """
    mpc = _rate_problem(OSQPSettings.tight())
    x0, u_prev = np.array([10.0, 1.0]), np.zeros(1)
    sol = mpc.solve(x0, u_prev=u_prev)
    assert sol.status is SolveStatus.OPTIMAL
    cost_daqp, U_daqp = daqp_peer(mpc.spec, x0, u_prev=u_prev)
    cost_cvx, U_cvx = cvxpy_peer(mpc.spec, x0, u_prev=u_prev)
    assert sol.cost == pytest.approx(cost_daqp, rel=tol("DAQP", "cost_rel"))
    assert sol.cost == pytest.approx(cost_cvx, rel=tol("CVXPY_CLARABEL_QP", "cost_rel"))
    np.testing.assert_allclose(sol.U, U_daqp, atol=tol("OSQP", "u_abs_tight"))
    np.testing.assert_allclose(sol.U, U_cvx, atol=tol("CVXPY_CLARABEL_QP", "u_abs"))
    # The rate bounds hold on the plan, including the first move from u_prev.
    moves = np.diff(np.concatenate([u_prev, sol.U.ravel()]))
    at = tol("OSQP", "active_abs_polished")
    assert np.all(np.abs(moves) <= 0.5 + at)
    assert moves[0] == pytest.approx(-0.5, abs=at)


def test_condensed_formulation_solves_the_reference_problems() -> None:
    mpc = _mpt3(OSQPSettings.tight(), state_constraints="hard", formulation="condensed")
    sol = mpc.solve(np.array([4.0, 0.0]))
    assert sol.status is SolveStatus.OPTIMAL
    np.testing.assert_allclose(sol.U.ravel(), MPT3_U, atol=MPT3_ATOL)
    assert sol.cost == pytest.approx(MPT3_COST, abs=MPT3_ATOL)
    assert sol.X.shape == (6, 2) and np.all(np.abs(sol.X) <= 5.0 + 1e-9)
    rate = OnlineMPC(
        double_integrator(),
        20,
        np.eye(2),
        1.0,
        terminal="none",
        u_min=-5,
        u_max=5,
        du_min=-0.5,
        du_max=0.5,
        settings=OSQPSettings.tight(),
        formulation="condensed",
    )
    x0, u_prev = np.array([10.0, 1.0]), np.zeros(1)
    sol = rate.solve(x0, u_prev=u_prev)
    cost_daqp, U_daqp = daqp_peer(rate.spec, x0, u_prev=u_prev)
    assert sol.cost == pytest.approx(cost_daqp, rel=tol("DAQP", "cost_rel"))
    np.testing.assert_allclose(sol.U, U_daqp, atol=tol("OSQP", "u_abs_tight"))


def _rate_row_steps(G: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Step k of each rate row of a condensed single-input G (−1 for the input-bound rows).

    A rate row of step k ≥ 1 has the two entries ±1 at u_k and u_{k−1}; the row of k = 0 has
    one entry (at u_0) and the u_prev term in S; an input-bound row has one entry and no S.
    """
    steps = np.full(G.shape[0], -1)
    for row in range(G.shape[0]):
        nonzero = np.flatnonzero(G[row])
        if nonzero.size == 2:
            steps[row] = nonzero.max()
        elif np.any(S[row] != 0):
            steps[row] = 0
    return steps


def _windowed_rate_cost(first: int, last: int) -> float:
    """Optimal cost with |u_k − u_{k−1}| ≤ 0.5 kept only for first ≤ k ≤ last (DAQP, exact)."""
    import daqp

    spec = rate_limited_double_integrator(OSQPSettings.tight()).spec
    cqp = condense(spec)
    theta = cqp.theta(np.array([10.0, 1.0]), np.zeros(1))
    steps = _rate_row_steps(cqp.G, cqp.S)
    keep = (steps == -1) | ((steps >= first) & (steps <= last))
    b = (cqp.w + cqp.S @ theta)[keep]
    U, _, flag, _ = daqp.solve(cqp.H, cqp.F @ theta, cqp.G[keep], b, np.full(b.size, -1e30))
    assert flag == 1
    return cqp.cost(U, theta)


def _windowed_rate_cost_cvxpy(first: int, last: int) -> float:
    """The same problem written out in cvxpy + Clarabel (no code shared with mpc)."""
    import cvxpy as cp

    A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([1.0, 0.5])
    x, u = cp.Variable((21, 2)), cp.Variable(20)
    cons = [x[0] == np.array([10.0, 1.0]), cp.abs(u) <= 5]
    cons += [x[k + 1] == A @ x[k] + B * u[k] for k in range(20)]
    cons += [cp.abs(u[k] - u[k - 1]) <= 0.5 for k in range(max(first, 1), last + 1)]
    if first == 0:
        cons.append(cp.abs(u[0] - 0.0) <= 0.5)
    cost = sum(cp.sum_squares(x[k]) + cp.square(u[k]) for k in range(20))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return float(prob.value)


def test_rate_limit_reference_value_is_a_windowed_rate_bound() -> None:
    """297.280032925402 (README, tol 1e-8) = the rate bound on k = 1..7 only.

    Variants tried with cvxpy + Clarabel at 1e-12 (the report lists them): N = 19, 20, 21;
    state cost over k = 0..N−1, 1..N, 0..N, 1..N−1; no terminal cost, Q, or the DARE P;
    the rate bound on every k (507.6113), on k ≥ 1 (297.298878), on no k (192.906); soft
    rate bounds with L1/L2 penalties 1, 10, 100; rate windows k = a..b. Only a window gives
    the published value: N = 20, Σ_{k=0}^{19} x_kᵀx_k + u_k², |u_k| ≤ 5, no terminal cost,
    |u_k − u_{k−1}| ≤ 0.5 for k = 1..7 (k = 1..8 is the same: the k = 8 bound is inactive) and
    neither on u_0 − u_prev nor for k ≥ 9. Which MPT3 setting produces that window is not
    established; the value is matched to 2e-9, the published tolerance is 1e-8.
    """
    assert _windowed_rate_cost(1, 7) == pytest.approx(MPT3_RATE_COST, abs=MPT3_RATE_TOL)
    assert _windowed_rate_cost(1, 8) == pytest.approx(MPT3_RATE_COST, abs=MPT3_RATE_TOL)
    assert _windowed_rate_cost_cvxpy(1, 7) == pytest.approx(MPT3_RATE_COST, abs=MPT3_RATE_TOL)
    # The neighbouring windows are far from it: the match is not a tolerance artefact.
    assert _windowed_rate_cost(1, 6) == pytest.approx(296.859116305825, abs=1e-7)
    assert _windowed_rate_cost(1, 19) == pytest.approx(297.298878350946, abs=1e-7)
    assert _windowed_rate_cost(0, 19) == pytest.approx(507.611283650704, abs=1e-7)
