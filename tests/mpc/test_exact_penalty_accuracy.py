"""Review S3 of the soft-bound fast path (:mod:`mpc.exact_penalty`, :mod:`mpc.osqp_`): every
answer labelled OPTIMAL is checked against the exact soft problem solved by cvxpy + Clarabel
(:func:`tests.mpc.peers.cvxpy_peer`, states as variables, no code shared with the condensed QP).
"""

from __future__ import annotations

import numpy as np
import pytest

from mpc import OSQPSettings, SolveStatus
from tests.mpc.peers import cvxpy_peer, soft_objective
from tests.mpc.test_soft_condensed import _pendulum_mpc
from tests.solver_tolerances import tol


def test_certified_mode_plans_match_the_exact_soft_optimum_on_a_kicked_loop() -> None:
    """The reviewer's loop (ep_pend_fix.py): pendulum-mpc at 2 ms from outside the bounds with
    a random kick, a square-wave setpoint. Before the fix (hard rows in state units, eps_abs
    1e-4) steps 27 and 39–42 were certified with commands off by 8e-3–0.27 V (a first-stage
    state row moves ~1e-4 per volt: violated by 6e-5 with all |y| ≈ 0), and rows "above" that
    ended below x_max were charged a negative penalty. Measured after: max |Δu| 2e-7 V over the
    600-step loop (423 certified).

    Every plan labelled OPTIMAL, a certified mode plan (ADMM or the active-set finish of
    :mod:`mpc.active_set`) or a polished slack QP, passed the exact-penalty KKT check
    (:mod:`mpc.penalty_kkt`) and is the exact optimum: within 1e-6 V of the peer, or (where
    Clarabel stops inside an active bound: step 10, u = 9.99982 against u_max = 10, 1.8e-4 V)
    with a lower soft objective than the peer's and a distance to it within the strong-convexity
    bound ``‖ΔU‖² ≤ 2 (J_peer − J) / λ_min(H)``. Measured on these 60 steps: 51 certified (19
    by the finish), 4 polished, 5 inaccurate (before the finish: 22 certified)."""
    fast = _pendulum_mpc(0.002)
    spec = fast.spec
    shortcut = fast._shortcut
    assert shortcut is not None
    rng = np.random.default_rng(3)
    x = np.array([0.3, 0.0, 0.4, 0.0]) + rng.normal(0, [0.1, 0.5, 0.2, 0.3])
    errors, cost_errors, slack_errors, polished_errors = [], [], [], []
    lam_min = float(np.linalg.eigvalsh(shortcut.kkt._H).min())  # ½UᵀHU: modulus λ_min(H)
    peer_inexact = 0
    for k in range(60):
        n_certified = fast.hard_shortcut_counts[1]
        shortcut.last_check = None
        sol = fast.solve(x, [0.4 * np.sign(np.sin(k / 50))])
        if sol.status is SolveStatus.OPTIMAL:
            assert shortcut.last_check is not None and shortcut.last_check.passed
            cost, U = cvxpy_peer(spec, x, x_s=sol.target.x_s, u_s=sol.target.u_s)
            # Our plan against the peer's, both scored by simulation (no code of the QPs).
            j_ours = soft_objective(spec, x, sol.U, sol.target.x_s, sol.target.u_s)
            j_peer = soft_objective(spec, x, U, sol.target.x_s, sol.target.u_s)
            assert j_ours <= j_peer + tol("EXACT_PENALTY", "objective_rel") * abs(j_peer)
            gap = np.sum((sol.U - U) ** 2)
            if np.max(np.abs(sol.U - U)) > tol("EXACT_PENALTY", "u_abs"):  # the peer is inexact
                assert gap <= 2.0 * (j_peer - j_ours) / lam_min + 1e-12
                peer_inexact += 1
                U = sol.U
        if fast.hard_shortcut_counts[1] > n_certified:
            assert sol.status is SolveStatus.OPTIMAL
            errors.append(float(np.max(np.abs(sol.U - U))))
            cost_errors.append((sol.cost - cost) / abs(cost))
            X = [x]
            for u in U:
                X.append(spec.A @ X[-1] + spec.B @ u)
            J = spec.bounded_states
            Xb = np.array(X[1:])[:, J]
            slack = np.maximum(0.0, np.maximum(Xb - spec.x_max[J], spec.x_min[J] - Xb))
            slack_errors.append(float(np.max(np.abs(sol.slack - slack))))
        elif sol.status is SolveStatus.OPTIMAL:
            polished_errors.append(float(np.max(np.abs(sol.U - U))))
        x = spec.A @ x + spec.B @ sol.u
    e = np.array(errors)
    assert e.size >= 45  # measured 51 of 60
    assert e.max() <= tol("EXACT_PENALTY", "u_abs"), f"certified plans off by up to {e.max():.3g} V"
    assert max(polished_errors, default=0.0) <= tol("EXACT_PENALTY", "u_abs")
    assert peer_inexact <= 2  # measured 1
    # The reported cost is the soft objective of the plan: the exact optimum to ~1e-9.
    assert np.max(np.abs(cost_errors)) <= tol("EXACT_PENALTY", "cost_rel_vs_cvxpy")
    assert max(slack_errors) <= tol("EXACT_PENALTY", "slack_abs_vs_rollout")


def test_cvxpy_peer_solves_the_soft_problem_of_the_tight_sparse_mpc() -> None:
    """The peer itself: equal to the sparse OnlineMPC at eps 1e-10 with polishing."""
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    x = np.array([0.3, 0.0, 0.4, 0.0])
    sol = tight.solve(x, [0.0])
    assert sol.slack.max() > 1e-3  # slacks active
    cost, U = cvxpy_peer(tight.spec, x, x_s=sol.target.x_s, u_s=sol.target.u_s)
    np.testing.assert_allclose(sol.U, U, atol=tol("CVXPY_CLARABEL_QP", "u_abs_vs_osqp_tight"))
    assert sol.cost == pytest.approx(cost, rel=tol("CVXPY_CLARABEL_QP", "cost_rel_vs_osqp_tight"))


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
    assert ref.slack.max() <= tol("OSQP", "slack_zero_abs")
    assert abs(u[0] - ref.u[0]) <= tol("EXACT_PENALTY", "u_abs")


def test_optimal_soft_solves_are_exact_and_failed_polishes_are_inaccurate() -> None:
    """Review S3/F2 (ep_polish.py): a double integrator with rate bounds and soft bounds from
    random states. OSQP says "solved" with a failed polish (status_polish −1) and ADMM's
    answer is 1e-2–0.25 V off (trials 24, 67, 89 and 102 were labelled OPTIMAL); now those
    are OPTIMAL_INACCURATE and every OPTIMAL command matches a tight sparse solve. (Trial 171,
    beyond this range, is a polish that reports success on a wrong active set, 2.6e-2 V off:
    not caught by the polish status but by the KKT check, tests.mpc.test_penalty_kkt.)"""
    import control

    from mpc import OnlineMPC

    sys_d = control.ss([[1, 0.1], [0, 1]], [[0.005], [0.1]], np.eye(2), 0, 0.1)
    kw: dict = dict(u_min=[-1], u_max=[1], du_min=[-0.3], du_max=[0.3], x_min=[-1, -0.5],
                    x_max=[1, 0.5])  # fmt: skip
    Q, R = np.diag([10.0, 1.0]), np.diag([0.1])
    fast = OnlineMPC(sys_d, 15, Q, R, formulation="condensed", **kw)
    tight = OnlineMPC(sys_d, 15, Q, R, formulation="sparse", settings=OSQPSettings.tight(), **kw)
    rng = np.random.default_rng(0)
    n_optimal = n_inaccurate = 0
    for _ in range(150):
        x = rng.normal(size=2) * rng.choice([0.1, 1, 5, 30])
        u_prev = rng.uniform(-1, 1, size=1)
        sol = fast.solve(x, np.zeros(0), u_prev=u_prev)
        ref = tight.solve(x, np.zeros(0), u_prev=u_prev)
        if sol.status is SolveStatus.OPTIMAL:
            n_optimal += 1
            if ref.status is SolveStatus.OPTIMAL:
                u_ref = ref.u[0]
            else:  # the tight sparse solve itself stops at max_iter on 5 of these states
                u_ref = cvxpy_peer(tight.spec, x, u_prev=u_prev)[1][0, 0]
            assert abs(sol.u[0] - u_ref) <= tol("OSQP", "u_abs_tight")
        n_inaccurate += sol.status is SolveStatus.OPTIMAL_INACCURATE
    # Measured 80 and 45 before the dense finish (mpc.dense_finish), which now solves every
    # inaccurate one exactly: 150 OPTIMAL.
    assert n_optimal >= 140


def test_hard_attempt_rounds_share_one_iteration_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """Review S3/F4: each mode round got the full cap, so an attempt could take up to
    MAX_ROUNDS times HARD_MAX_ITER iterations; now the rounds (and the warm re-solves of the
    primal-residual check) share it. A contract check with a cap of 6 on the kicked loop: the
    overrun itself did not occur on this loop before the fix (caps 6–30 tried), so this test
    guards the shared budget rather than reproducing the review's 99-iteration attempt."""
    import mpc.exact_penalty as ep

    monkeypatch.setattr(ep, "HARD_MAX_ITER", 6)
    fast = _pendulum_mpc(0.002)
    shortcut = fast._shortcut
    assert shortcut is not None
    attempts: list[int] = []
    solve = shortcut.solve

    def counted(**kw: bool) -> tuple:
        raw, certified = solve(**kw)
        attempts.append(raw.iterations)
        return raw, certified

    monkeypatch.setattr(shortcut, "solve", counted)
    spec = fast.spec
    rng = np.random.default_rng(3)
    x = np.array([0.3, 0.0, 0.4, 0.0]) + rng.normal(0, [0.1, 0.5, 0.2, 0.3])
    for k in range(60):
        sol = fast.solve(x, [0.4 * np.sign(np.sin(k / 50))])
        x = spec.A @ x + spec.B @ sol.u
    assert len(attempts) == 60 and max(attempts) <= 6
