"""OnlineMPC: fallbacks, statistics, updates without setup, tracking, soft constraints."""

from __future__ import annotations

import control
import numpy as np
import pytest

from mpc import (
    CommandSource,
    DimensionMismatch,
    InfeasibleConstraints,
    InfeasibleTarget,
    InvalidParameter,
    NonFiniteInput,
    NotDiscreteTime,
    NotStabilizable,
    OnlineMPC,
    OSQPSettings,
    SolveStatus,
)
from tests.mpc.models import cart_pendulum, double_integrator
from tests.mpc.peers import cvxpy_peer
from tests.solver_tolerances import tol


def _pendulum_mpc(**kw: object) -> OnlineMPC:
    defaults: dict[str, object] = dict(
        u_min=-20.0,
        u_max=20.0,
        x_min=[-0.26, -np.inf, -0.5, -np.inf],
        x_max=[0.26, np.inf, 0.5, np.inf],
        tracked_outputs=[1],
    )
    defaults.update(kw)
    return OnlineMPC(cart_pendulum(), 30, np.diag([10.0, 1.0, 10.0, 1.0]), 0.01, **defaults)


def test_closed_loop_tracks_cart_setpoint_without_offset() -> None:
    sys = cart_pendulum()
    mpc = _pendulum_mpc()
    x = np.array([0.05, 0.0, 0.0, 0.0])
    for _ in range(400):
        x = sys.A @ x + sys.B @ mpc.step(x, [0.2])
    np.testing.assert_allclose(x, [0.0, 0.0, 0.2, 0.0], atol=1e-3)
    target = mpc.target
    np.testing.assert_allclose(target.x_s, [0.0, 0.0, 0.2, 0.0], atol=1e-12)
    stats = mpc.statistics()
    assert stats.n_steps == 400
    assert stats.source_counts == {"qp": 400}
    assert stats.step_median_s <= stats.step_p99_s <= stats.step_max_s


def test_fallback_shifted_plan_then_lqr_with_max_iter_one() -> None:
    sys = cart_pendulum()
    # The sparse form: one ADMM iteration never solves it (the condensed soft form with
    # polishing sometimes does, which is not what this test is about).
    mpc = _pendulum_mpc(formulation="sparse")
    x = np.array([0.05, 0.0, 0.0, 0.0])
    u_plan = mpc.solve(x).U  # one good solve: the plan to shift
    x = sys.A @ x + sys.B @ u_plan[0]
    mpc.update_settings(OSQPSettings.control(max_iter=1, check_termination=1))
    sources, commands = [], []
    for _ in range(40):
        sol = mpc.solve(x)
        sources.append(sol.source)
        commands.append(sol.u)
        assert sol.status in (SolveStatus.MAX_ITER, SolveStatus.OPTIMAL_INACCURATE)
        x = sys.A @ x + sys.B @ sol.u
    # Steps 1..N−1 of the old plan, then the LQR law; never a non-finite command.
    assert sources[: mpc.spec.horizon - 1] == [CommandSource.SHIFTED_PLAN] * 29
    assert set(sources[29:]) == {CommandSource.LQR}
    np.testing.assert_allclose(commands[0], np.clip(u_plan[1], -20, 20))
    assert np.all(np.isfinite(commands))
    events = mpc.events
    assert len(events) == 40
    assert events[0].source is CommandSource.SHIFTED_PLAN
    assert events[-1].source is CommandSource.LQR
    # The LQR law of the fallback stabilises the pendulum.
    assert abs(x[0]) < 0.05
    lqr_u = mpc.lqr_command(x)
    assert np.all(np.abs(lqr_u) <= 20.0)


def test_fallback_with_tiny_time_limit_keeps_command_finite() -> None:
    mpc = _pendulum_mpc(settings=OSQPSettings.control(time_limit_s=1e-9))
    u = mpc.step(np.array([0.1, 0.0, 0.0, 0.0]))
    assert np.all(np.isfinite(u)) and abs(u[0]) <= 20.0
    stats = mpc.statistics()
    assert stats.status_counts.get("time_limit", 0) == 1
    assert stats.source_counts == {"lqr": 1}


def test_update_weights_and_bounds_without_setup_matches_fresh_problem() -> None:
    x0 = np.array([0.05, 0.0, 0.1, 0.0])
    mpc = _pendulum_mpc(settings=OSQPSettings.tight())
    mpc.step(x0)
    mpc.update(Q=np.diag([20.0, 2.0, 5.0, 1.0]), R=0.1, u_max=5.0, u_min=-5.0)
    updated = mpc.solve(x0, u_prev=[0.0])
    fresh = _pendulum_mpc(settings=OSQPSettings.tight(), u_min=-5.0, u_max=5.0)
    fresh.update(Q=np.diag([20.0, 2.0, 5.0, 1.0]), R=0.1)
    ref = OnlineMPC(
        cart_pendulum(),
        30,
        np.diag([20.0, 2.0, 5.0, 1.0]),
        0.1,
        u_min=-5.0,
        u_max=5.0,
        x_min=[-0.26, -np.inf, -0.5, -np.inf],
        x_max=[0.26, np.inf, 0.5, np.inf],
        tracked_outputs=[1],
        settings=OSQPSettings.tight(),
    ).solve(x0)
    np.testing.assert_allclose(updated.U, ref.U, atol=tol("OSQP", "u_abs_tight"))
    assert updated.cost == pytest.approx(ref.cost, rel=tol("OSQP", "cost_rel"))
    assert np.max(np.abs(updated.U)) <= 5.0 + 1e-9


def test_update_rejects_new_rows() -> None:
    mpc = _pendulum_mpc()
    with pytest.raises(InvalidParameter, match="same QP rows"):
        mpc.update(du_max=1.0, du_min=-1.0)
    with pytest.raises(InvalidParameter, match="horizon"):
        mpc.update(horizon=10)


def test_soft_constraints_exact_penalty_and_always_feasible() -> None:
    """Soft = hard where the hard problem is feasible; the soft QP stays solvable where not."""
    spec_kw = dict(terminal="none", u_min=-1, u_max=1, x_min=-5, x_max=5)
    x_feasible = np.array([4.0, 0.0])
    soft = OnlineMPC(
        double_integrator(), 5, np.eye(2), 1.0, settings=OSQPSettings.tight(), **spec_kw
    )
    hard = OnlineMPC(
        double_integrator(),
        5,
        np.eye(2),
        1.0,
        settings=OSQPSettings.tight(),
        state_constraints="hard",
        **spec_kw,
    )
    s, h = soft.solve(x_feasible), hard.solve(x_feasible)
    np.testing.assert_allclose(s.U, h.U, atol=tol("OSQP", "u_abs_tight"))
    assert np.max(s.slack) <= tol("OSQP", "slack_zero_abs")
    # From x0 = [4.9, 3] the cart must overshoot x_1 ≤ 5 whatever u does: hard is infeasible.
    x_bad = np.array([4.9, 3.0])
    sol = soft.solve(x_bad)
    assert sol.status is SolveStatus.OPTIMAL and sol.source is CommandSource.QP
    assert np.max(sol.slack) > 1.0
    cost_peer, U_peer = cvxpy_peer(soft.spec, x_bad)
    np.testing.assert_allclose(sol.U, U_peer, atol=tol("CVXPY_CLARABEL_QP", "u_abs"))
    assert sol.cost == pytest.approx(cost_peer, rel=tol("CVXPY_CLARABEL_QP", "cost_rel"))
    bad = hard.solve(x_bad)  # the plan from x_feasible is shifted first ...
    assert bad.status is SolveStatus.INFEASIBLE
    assert bad.source is CommandSource.SHIFTED_PLAN and np.all(np.isfinite(bad.u))
    hard.reset()  # ... and without a plan the saturated LQR law is applied
    bad = hard.solve(x_bad)
    assert bad.source is CommandSource.LQR and np.all(np.isfinite(bad.u))


def test_input_disturbance_shifts_target() -> None:
    """With x⁺ = A x + B (u + d) the steady input compensates the disturbance: u_s = −d."""
    mpc = _pendulum_mpc()
    mpc.step(np.zeros(4), [0.1], disturbance=[1.5])
    assert mpc.target.u_s[0] == pytest.approx(-1.5, abs=1e-9)
    np.testing.assert_allclose(mpc.target.x_s, [0, 0, 0.1, 0], atol=1e-9)


def test_infeasible_target_is_reported() -> None:
    with pytest.raises(InfeasibleTarget, match="input bounds"):
        _pendulum_mpc().step(np.zeros(4), [0.1], disturbance=[25.0])
    # Tracking the cart velocity at a nonzero value has no steady state.
    mpc = OnlineMPC(cart_pendulum(), 10, np.eye(4), 1.0, tracked_outputs=[2])
    with pytest.raises(InfeasibleTarget, match="no steady state") as info:
        mpc.step(np.zeros(4), [0.3])
    assert info.value.residual > 0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(Q=np.eye(3)), DimensionMismatch, "Q must have shape"),
        (dict(R=0.0), InvalidParameter, "positive definite"),
        (dict(u_min=2.0, u_max=1.0), InfeasibleConstraints, "u_min/u_max"),
        (dict(du_min=0.1, du_max=1.0), InfeasibleConstraints, "contain 0"),
        (dict(x_max=[1.0, np.nan, 1.0, 1.0]), NonFiniteInput, "x_max"),
        (dict(horizon=0), InvalidParameter, "horizon"),
        (dict(state_constraints="medium"), InvalidParameter, "state_constraints"),
    ],
)
def test_bad_setup_arguments(kwargs: dict, error: type, match: str) -> None:
    args: dict[str, object] = dict(model=cart_pendulum(), horizon=10, Q=np.eye(4), R=1.0)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        OnlineMPC(**args)  # type: ignore[arg-type]


def test_continuous_model_rejected() -> None:
    sys_c = control.ss(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), 0)
    with pytest.raises(NotDiscreteTime, match="c2d"):
        OnlineMPC(sys_c, 5, 1.0, 1.0)


def test_non_stabilisable_model_rejected() -> None:
    # Second state unstable (λ = 1.2) and not reachable from the input.
    sys = control.ss(np.diag([0.5, 1.2]), [[1.0], [0.0]], np.eye(2), np.zeros((2, 1)), 0.1)
    with pytest.raises(NotStabilizable) as info:
        OnlineMPC(sys, 5, np.eye(2), 1.0)
    np.testing.assert_allclose(info.value.eigenvalues, [1.2])


def test_bad_step_arguments() -> None:
    mpc = _pendulum_mpc()
    with pytest.raises(DimensionMismatch, match=r"x must have shape \(4,\)"):
        mpc.step(np.zeros(3))
    with pytest.raises(NonFiniteInput, match="x must be finite"):
        mpc.step(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(NonFiniteInput, match="reference"):
        mpc.step(np.zeros(4), [np.inf])
    with pytest.raises(DimensionMismatch, match="reference"):
        mpc.step(np.zeros(4), [0.0, 1.0])


def test_affine_term_equals_input_disturbance_form() -> None:
    sys = cart_pendulum()
    x0 = np.array([0.02, 0.0, 0.05, 0.0])
    a = _pendulum_mpc(settings=OSQPSettings.tight()).solve(x0, [0.1], disturbance=[0.8])
    b = _pendulum_mpc(settings=OSQPSettings.tight()).solve(
        x0, [0.1], affine=np.asarray(sys.B)[:, 0] * 0.8
    )
    np.testing.assert_allclose(a.U, b.U, atol=tol("OSQP", "u_abs_tight"))
    np.testing.assert_allclose(a.target.u_s, b.target.u_s, atol=1e-12)
    with pytest.raises(InvalidParameter, match="affine"):
        _pendulum_mpc().step(x0, [0.1], disturbance=[0.1], affine=np.zeros(4))


def test_saturated_target_instead_of_error_when_asked() -> None:
    mpc = _pendulum_mpc(infeasible_target="saturate")
    u = mpc.step(np.zeros(4), [0.1], disturbance=[25.0])  # needs u_s = −25 N, bound 20 N
    assert np.isfinite(u).all()
    assert mpc.target.u_s[0] == pytest.approx(-20.0)
    assert mpc.target_saturations == 1
    with pytest.raises(InvalidParameter, match="infeasible_target"):
        _pendulum_mpc(infeasible_target="ignore")


def test_condensed_and_sparse_closed_loops_agree() -> None:
    """Same problem (hard state bounds, rate limits, tracking, disturbance) in both forms."""
    sys = cart_pendulum()
    kw: dict[str, object] = dict(
        state_constraints="hard", du_min=-4.0, du_max=4.0, settings=OSQPSettings.tight()
    )
    sparse = _pendulum_mpc(**kw)
    condensed = _pendulum_mpc(formulation="condensed", **kw)
    x_a = x_b = np.array([0.05, 0.0, 0.0, 0.0])
    for k in range(60):
        r, d = [0.2 if k < 30 else 0.0], [0.5]
        u_a = sparse.step(x_a, r, disturbance=d)
        u_b = condensed.step(x_b, r, disturbance=d)
        np.testing.assert_allclose(u_b, u_a, atol=tol("OSQP", "u_abs_tight"))
        x_a = sys.A @ x_a + sys.B @ (u_a + 0.5)
        x_b = sys.A @ x_b + sys.B @ (u_b + 0.5)
    a, b = sparse.solve(x_a, [0.0]), condensed.solve(x_b, [0.0])
    assert b.cost == pytest.approx(a.cost, rel=tol("OSQP", "cost_rel"))
    np.testing.assert_allclose(b.X, a.X, atol=tol("OSQP", "x_abs_tight"))
    condensed.update(R=0.1, u_max=10.0, u_min=-10.0)
    sparse.update(R=0.1, u_max=10.0, u_min=-10.0)
    np.testing.assert_allclose(
        condensed.step(x_b, [0.1]), sparse.step(x_a, [0.1]), atol=tol("OSQP", "u_abs_tight")
    )


def test_condensed_soft_state_bounds_match_the_sparse_form() -> None:
    """Soft bounds in the condensed form (slacks after U): same plan, slacks and cost."""
    sys = cart_pendulum()
    tight = OSQPSettings.tight(eps_abs=1e-7, eps_rel=1e-7)  # polished: exact active set
    sparse = _pendulum_mpc(formulation="sparse", settings=tight, soft_quadratic=0.5)
    condensed = _pendulum_mpc(formulation="condensed", settings=tight, soft_quadratic=0.5)
    assert condensed.layout.has_slacks and condensed.layout.n_variables == 30 + 30 * 2
    # From α = 0.3 rad the bound |α| ≤ 0.26 rad cannot hold at once: slacks are active.
    x = np.array([0.3, 0.5, 0.4, 0.0])
    a, b = sparse.solve(x, [0.1]), condensed.solve(x, [0.1])
    assert np.max(a.slack) > 1e-3
    np.testing.assert_allclose(b.U, a.U, atol=tol("OSQP", "u_abs_tight"))
    np.testing.assert_allclose(b.slack, a.slack, atol=tol("OSQP", "x_abs_tight"))
    np.testing.assert_allclose(b.X, a.X, atol=tol("OSQP", "x_abs_tight"))
    assert b.cost == pytest.approx(a.cost, rel=tol("OSQP", "cost_rel"))
    for k in range(6):  # and in closed loop, with the weights changed on the way
        if k == 3:
            sparse.update(soft_penalty=500.0, soft_quadratic=1.0)
            condensed.update(soft_penalty=500.0, soft_quadratic=1.0)
        u_a, u_b = sparse.step(x, [0.1]), condensed.step(x, [0.1])
        np.testing.assert_allclose(u_b, u_a, atol=tol("OSQP", "u_abs_tight"))
        x = sys.A @ x + sys.B @ u_a
