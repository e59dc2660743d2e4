"""Review S3 of the soft-bound fast path (:mod:`mpc.exact_penalty`, :mod:`mpc.osqp_`): every
answer labelled OPTIMAL is checked against the exact soft problem solved by cvxpy + Clarabel
(:func:`tests.mpc.peers.cvxpy_peer`, states as variables, no code shared with the condensed QP).
"""

from __future__ import annotations

import numpy as np
import pytest

from mpc import OSQPSettings, SolveStatus
from tests.mpc.peers import cvxpy_peer
from tests.mpc.test_soft_condensed import _pendulum_mpc


def test_certified_mode_plans_match_the_exact_soft_optimum_on_a_kicked_loop() -> None:
    """The reviewer's loop (ep_pend_fix.py): pendulum-mpc at 2 ms from outside the bounds with
    a random kick, a square-wave setpoint. Before the fix (hard rows in state units, eps_abs
    1e-4) steps 27 and 39–42 were certified with commands off by 8e-3–0.27 V (a first-stage
    state row moves ~1e-4 per volt: violated by 6e-5 with all |y| ≈ 0), and rows "above" that
    ended below x_max were charged a negative penalty. Measured after: max |Δu| 2e-7 V over the
    600-step loop (423 certified)."""
    fast = _pendulum_mpc(0.002)
    spec = fast.spec
    rng = np.random.default_rng(3)
    x = np.array([0.3, 0.0, 0.4, 0.0]) + rng.normal(0, [0.1, 0.5, 0.2, 0.3])
    errors, cost_errors, slack_errors = [], [], []
    for k in range(60):
        n_certified = fast.hard_shortcut_counts[1]
        sol = fast.solve(x, [0.4 * np.sign(np.sin(k / 50))])
        if fast.hard_shortcut_counts[1] > n_certified:
            assert sol.status is SolveStatus.OPTIMAL
            cost, U = cvxpy_peer(spec, x, x_s=sol.target.x_s, u_s=sol.target.u_s)
            errors.append(float(np.max(np.abs(sol.U - U))))
            cost_errors.append((sol.cost - cost) / abs(cost))
            X = [x]
            for u in U:
                X.append(spec.A @ X[-1] + spec.B @ u)
            J = spec.bounded_states
            Xb = np.array(X[1:])[:, J]
            slack = np.maximum(0.0, np.maximum(Xb - spec.x_max[J], spec.x_min[J] - Xb))
            slack_errors.append(float(np.max(np.abs(sol.slack - slack))))
        x = spec.A @ x + spec.B @ sol.u
    e = np.array(errors)
    assert e.size >= 20  # the steps after the transient (measured: 25 of 60)
    assert e.max() <= 1e-6, f"certified plans off by up to {e.max():.3g} V"
    # The reported cost is the soft objective of the plan: the exact optimum to ~1e-9.
    assert np.max(np.abs(cost_errors)) <= 1e-8
    assert max(slack_errors) <= 1e-8


def test_cvxpy_peer_solves_the_soft_problem_of_the_tight_sparse_mpc() -> None:
    """The peer itself: equal to the sparse OnlineMPC at eps 1e-10 with polishing."""
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    x = np.array([0.3, 0.0, 0.4, 0.0])
    sol = tight.solve(x, [0.0])
    assert sol.slack.max() > 1e-3  # slacks active
    cost, U = cvxpy_peer(tight.spec, x, x_s=sol.target.x_s, u_s=sol.target.u_s)
    np.testing.assert_allclose(sol.U, U, atol=1e-7)
    assert sol.cost == pytest.approx(cost, rel=1e-9)


def test_update_to_a_linear_penalty_turns_the_hard_attempts_back_on() -> None:
    """Review S3/F3: with σ > 0 an active slack turns the hard attempts off until a soft plan
    has none; update(soft_quadratic=0) must turn them back on (before: 0 of 20 calm steps
    attempted). The certified commands are those of a tight sparse solve of the σ = 0 problem."""
    fast = _pendulum_mpc(0.002, soft_quadratic=10.0)
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    fast.solve(np.array([0.3, 0.0, 0.4, 0.0]), [0.0])  # active slack: attempts off (σ > 0)
    fast.update(soft_quadratic=0.0)
    inside = np.array([0.02, 0.0, 0.0, 0.0])
    before = fast.hard_shortcut_counts
    for _ in range(20):
        u = fast.step(inside, [0.0])
    assert fast.hard_shortcut_counts[0] - before[0] == 20
    assert fast.hard_shortcut_counts[1] - before[1] >= 15  # measured 18: the jump inside
    ref = tight.solve(inside, [0.0])
    assert ref.slack.max() <= 1e-9
    assert abs(u[0] - ref.u[0]) <= 1e-6
