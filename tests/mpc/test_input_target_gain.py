"""The moving input target ‖u_k − u_s − M (x_k − x_s)‖²_R: QP forms, cost, LQR with cross term."""

from __future__ import annotations

import control
import numpy as np
import pytest

from mpc import InvalidParameter, OnlineMPC, OSQPSettings, solve_lqr
from mpc.condensed import condense
from tests.mpc.models import cart_pendulum
from tests.mpc.peers import cvxpy_peer, rollout_cost
from tests.solver_tolerances import tol

_M = np.array([[0.8, -0.3, 2.0, 0.5]])  # an arbitrary gain: only the maths is checked


def _mpc(formulation: str, **kw: object) -> OnlineMPC:
    return OnlineMPC(
        cart_pendulum(),
        12,
        np.diag([10.0, 1.0, 10.0, 1.0]),
        0.2,
        u_min=-6.0,
        u_max=6.0,
        du_min=-2.0,
        du_max=2.0,
        tracked_outputs=[1],
        input_target_gain=_M,
        formulation=formulation,
        settings=OSQPSettings.tight(),
        **kw,
    )


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_both_forms_solve_the_cross_term_cost_of_the_definition(formulation: str) -> None:
    """Plan and cost against cvxpy + Clarabel written from the definition (tests/mpc/peers.py)."""
    mpc = _mpc(formulation)
    x0 = np.array([0.06, -0.1, 0.02, 0.0])
    sol = mpc.solve(x0, [0.1], u_prev=[0.5])
    t = sol.target
    cost_peer, U_peer = cvxpy_peer(mpc.spec, x0, u_prev=np.array([0.5]), x_s=t.x_s, u_s=t.u_s)
    np.testing.assert_allclose(sol.U, U_peer, atol=tol("CVXPY_CLARABEL_QP", "u_abs") * 10)
    assert sol.cost == pytest.approx(cost_peer, rel=tol("CVXPY_CLARABEL_QP", "cost_rel") * 10)
    # The reported cost is the cost of the plan, recomputed by a rollout of the model.
    assert sol.cost == pytest.approx(
        rollout_cost(mpc.spec, x0, sol.U, t.x_s, t.u_s), rel=tol("OSQP", "cost_rel")
    )
    assert np.max(np.abs(sol.U)) > 2.0  # the rate bound (from u_prev = 0.5) is active at k = 0


def test_zero_gain_is_the_usual_cost_and_the_explicit_form_refuses_a_gain() -> None:
    x0 = np.array([0.06, -0.1, 0.02, 0.0])
    with_gain = _mpc("condensed").spec
    assert with_gain.has_input_target_gain
    a = OnlineMPC(cart_pendulum(), 12, np.eye(4), 0.2, settings=OSQPSettings.tight())
    b = OnlineMPC(
        cart_pendulum(),
        12,
        np.eye(4),
        0.2,
        input_target_gain=np.zeros((1, 4)),
        settings=OSQPSettings.tight(),
    )
    np.testing.assert_array_equal(a.spec.P_N, b.spec.P_N)
    np.testing.assert_allclose(a.solve(x0).U, b.solve(x0).U, atol=1e-12)
    with pytest.raises(InvalidParameter, match="input_target_gain"):
        condense(with_gain)
    with pytest.raises(Exception, match="input_target_gain"):
        OnlineMPC(cart_pendulum(), 5, np.eye(4), 1.0, input_target_gain=np.ones((2, 4)))


def test_lqr_with_cross_term_equals_lqr_of_the_shifted_input() -> None:
    """v = u − M x turns the cross-term problem into a plain one on (A + BM, B): same P,
    and K = K_v − M (an independent computation of the same law)."""
    sys = cart_pendulum()
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    Q, R = np.diag([10.0, 1.0, 10.0, 1.0]), np.array([[0.2]])
    cross = solve_lqr(A, B, Q + _M.T @ R @ _M, R, S=-_M.T @ R)
    shifted = solve_lqr(A + B @ _M, B, Q, R)
    np.testing.assert_allclose(cross.P, shifted.P, rtol=1e-8)
    np.testing.assert_allclose(cross.K, shifted.K - _M, rtol=1e-8, atol=1e-8)
    assert np.all(np.abs(cross.closed_loop_eigenvalues) < 1.0)
    # The spec's terminal DARE and fallback law are this LQR.
    spec = _mpc("sparse").spec
    np.testing.assert_allclose(spec.P_N, cross.P, rtol=1e-8)


def test_exosystem_on_the_manifold_costs_nothing() -> None:
    """x = (x_p, w) with w⁺ = S w; on x_p = Π w with u = Γ w the stage cost is zero when
    M = [0, Γ] and Q weighs x_p − Π w, so the MPC plan is u_k = Γ Sᵏ w and its cost 0."""
    c, s = np.cos(0.2), np.sin(0.2)
    A_p = np.array([[1.0, 0.1], [0.0, 1.0]])
    B_p = np.array([[0.005], [0.1]])
    E = np.array([[0.0, 0.0], [0.1, 0.0]])
    S = np.array([[c, s], [-s, c]])
    # Regulator equations Π S = A Π + B Γ + E, e_1ᵀ Π = 0, solved by vectorisation.
    top = np.hstack([np.kron(S.T, np.eye(2)) - np.kron(np.eye(2), A_p), -np.kron(np.eye(2), B_p)])
    bottom = np.hstack([np.kron(np.eye(2), [[1.0, 0.0]]), np.zeros((2, 2))])
    sol = np.linalg.solve(
        np.vstack([top, bottom]), np.concatenate([E.reshape(-1, order="F"), [0, 0]])
    )
    Pi, Gamma = sol[:4].reshape(2, 2, order="F"), sol[4:].reshape(1, 2, order="F")
    np.testing.assert_allclose(Pi @ S, A_p @ Pi + B_p @ Gamma + E, atol=1e-12)
    A = np.block([[A_p, E], [np.zeros((2, 2)), S]])
    B = np.vstack([B_p, np.zeros((2, 1))])
    Ex = np.hstack([np.eye(2), -Pi])
    M = np.hstack([np.zeros((1, 2)), Gamma])
    mpc = OnlineMPC(
        control.ss(A, B, np.eye(4), np.zeros((4, 1)), 0.1),
        15,
        Ex.T @ np.diag([5.0, 1.0]) @ Ex,
        0.1,
        terminal=Ex.T @ np.diag([50.0, 5.0]) @ Ex,
        input_target_gain=M,
        u_min=-50.0,
        u_max=50.0,
        settings=OSQPSettings.tight(),
    )
    w = np.array([0.4, -0.7])
    sol = mpc.solve(np.concatenate([Pi @ w, w]))
    expected = np.array([Gamma @ np.linalg.matrix_power(S, k) @ w for k in range(15)])
    np.testing.assert_allclose(sol.U, expected, atol=tol("OSQP", "u_abs_tight"))
    assert abs(sol.cost) <= tol("OSQP", "cost_zero_abs")
