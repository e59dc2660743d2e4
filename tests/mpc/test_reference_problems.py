"""The MPT3 double-integrator reference problems (shared/reference/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import OnlineMPC, OSQPSettings, SolveStatus
from tests.mpc.models import double_integrator, rate_limited_double_integrator
from tests.mpc.peers import cvxpy_peer, daqp_peer, rollout_cost
from tests.solver_tolerances import tol

# MPT3 double integrator, N = 5, |u| ≤ 1, |x_i| ≤ 5, no terminal penalty, x0 = [4, 0].
MPT3_COST = 32.4898
MPT3_U = np.array([-1.0, -1.0, 0.1393, 0.3361, 0.0])
MPT3_ATOL = 1e-4  # as published (4 decimals)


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
    297.280032925402 is NOT reproduced by this formulation (nor by any of the variants we tried:
    with the rate bound on u_0 the optimum is 507.6113; without it 297.2989); see the report.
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
    assert np.all(np.abs(moves) <= 0.5 + 1e-9)
    assert moves[0] == pytest.approx(-0.5, abs=1e-9)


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
