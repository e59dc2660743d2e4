"""Soft state bounds on the fast path: the rig runner's ``pendulum-mpc`` problem (N = 20 at
2 ms, |α| ≤ 15°, |x| ≤ 0.5 m soft with ρ = 1e3) is condensed by ``formulation="auto"`` and its
commands match a tight solve of the same problem along a closed loop with the slacks active."""

from __future__ import annotations

import numpy as np

from frictionlab.controller_registry import pendulum_mpc_law
from mpc import OnlineMPC, OSQPSettings, SolveStatus
from mpc.online import CONDENSED_SOFT_MAX_PENALTY_RATIO, soft_penalty_ratio
from tests.solver_tolerances import tol


def _pendulum_mpc(sample_time_s: float, **kw: object) -> OnlineMPC:
    """The ``pendulum-mpc`` law of ``frictionlab.controller_registry`` (its defaults)."""
    mpc: OnlineMPC = pendulum_mpc_law(sample_time_s, **kw)
    return mpc


def test_auto_condenses_the_soft_pendulum_problem_and_polishes() -> None:
    mpc = _pendulum_mpc(0.002)
    assert mpc.formulation == "condensed" and mpc.layout.has_slacks
    assert mpc.settings == OSQPSettings.control("condensed", soft_state_bounds=True)
    assert mpc.settings.polishing
    assert soft_penalty_ratio(mpc.spec) < CONDENSED_SOFT_MAX_PENALTY_RATIO
    # The same problem with a penalty too large for the condensed preset stays sparse.
    assert _pendulum_mpc(0.002, soft_penalty=1e7).formulation == "sparse"


def test_soft_condensed_commands_match_a_tight_solve_with_active_slacks() -> None:
    """From outside the bounds (α = 0.3 rad > 15°), a setpoint step and a kick; 300 steps.

    Reference: the same problem in the sparse form at eps 1e-10 with polishing. Measured
    (2026-12, with the active-set finish of :mod:`mpc.active_set`): slacks active on 287
    steps; 286 steps certified (273 with active slacks, 40 by the finish; |Δu| ≤ 2.5e-7 V,
    slacks to 1e-10, cost to 1e-14 relative), 1 polished soft solve, 13 inaccurate (|Δu| ≤
    2.6e-6 V), no fallback. Before the finish: 240 certified, the others polished soft solves
    (all but 2 within 1e-6 V) and, after the kick, ADMM solves that stopped inaccurate at the
    budget (up to 2.1 V) and 2 fallbacks. The sparse real-time preset is off by 1 V in the
    median on the same loop.
    """
    fast = _pendulum_mpc(0.002)
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    A, B = fast.spec.A, fast.spec.B
    x = np.array([0.3, 0.0, 0.4, 0.0])
    errors, slack_errors, cost_errors = [], [], []
    active, certified, polished = [], [], []
    for k in range(300):
        r = [0.0 if k < 150 else 0.4]
        ref = tight.solve(x, r)
        assert ref.status is SolveStatus.OPTIMAL
        n_certified = fast.hard_shortcut_counts[1]
        sol = fast.solve(x, r)
        certified.append(fast.hard_shortcut_counts[1] > n_certified)
        polished.append(sol.status is SolveStatus.OPTIMAL and not certified[-1])
        active.append(ref.slack.max() > 1e-6)
        errors.append(abs(sol.u[0] - ref.u[0]))
        slack_errors.append(float(np.max(np.abs(sol.slack - ref.slack))))
        cost_errors.append(abs(sol.cost - ref.cost) / abs(ref.cost))
        x = A @ x + B @ ref.u
        if k == 200:
            x = x + np.array([0.08, 0.5, 0.0, 0.3])
    e, es, ec = np.array(errors), np.array(slack_errors), np.array(cost_errors)
    act, cert, pol = np.array(active), np.array(certified), np.array(polished)
    assert act.sum() >= 250  # the slacks are active on most steps
    assert np.median(e[act]) <= tol("EXACT_PENALTY", "u_abs") and np.median(e) <= tol(
        "EXACT_PENALTY", "u_abs"
    )
    # Certified mode QPs, most of them with active slacks: exact.
    assert (cert & act).sum() >= 260
    assert e[cert].max() <= tol("EXACT_PENALTY", "u_abs") and es[cert].max() <= tol(
        "EXACT_PENALTY", "slack_abs"
    )
    assert ec[cert].max() <= tol("EXACT_PENALTY", "cost_rel_vs_tight")
    # Polished soft solves (OPTIMAL only when they pass the KKT check): exact.
    assert e[pol].max(initial=0.0) <= tol("EXACT_PENALTY", "u_abs")
    # The inaccurate solves of the kick transient: few and close.
    assert (e > tol("EXACT_PENALTY", "u_abs")).sum() <= 5 and e.max() <= tol(
        "EXACT_PENALTY", "u_abs_transient_max"
    )
    assert fast.statistics().n_fallbacks == 0


def test_hard_shortcut_is_exact_where_no_slack_is_active() -> None:
    """A calm loop near the setpoint: every step certified by the hard QP, same command."""
    fast = _pendulum_mpc(0.002)
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    A, B = fast.spec.A, fast.spec.B
    rng = np.random.default_rng(1)
    x = np.array([0.02, 0.0, 0.0, 0.0])
    errors = []
    for k in range(200):
        r = [0.1 if k >= 100 else -0.1]
        ref = tight.solve(x, r)
        assert ref.slack.max() <= tol("OSQP", "slack_zero_abs")
        errors.append(abs(fast.step(x, r)[0] - ref.u[0]))
        x = A @ x + B @ ref.u + rng.normal(0.0, [1e-4, 1e-2, 1e-5, 1e-3])
    assert fast.hard_shortcut_counts == (200, 200)
    # Measured: median 1.3e-8 V, max 6.3e-7 V.
    assert np.median(errors) <= tol("EXACT_PENALTY", "u_abs") and max(errors) <= tol(
        "EXACT_PENALTY", "u_abs_calm_max"
    )


def test_hard_shortcut_follows_updates_of_bounds_weights_and_penalty() -> None:
    """update() reaches the hard QP too: the certified command is that of the new problem."""
    fast = _pendulum_mpc(0.002)
    tight = _pendulum_mpc(0.002, formulation="sparse", settings=OSQPSettings.tight())
    x = np.array([0.05, 0.0, 0.1, 0.0])
    before = fast.hard_shortcut_counts
    for mpc in (fast, tight):
        mpc.update(R=np.diag([0.2]), x_max=[0.2, np.inf, 0.5, np.inf], soft_penalty=500.0)
    for _ in range(5):  # a few warm-started samples at the same state
        u_fast = fast.step(x, [0.0])
    ref = tight.solve(x, [0.0])
    assert ref.slack.max() <= tol("OSQP", "slack_zero_abs")  # nothing active: the shortcut applies
    assert fast.hard_shortcut_counts[1] - before[1] == 5
    assert abs(u_fast[0] - ref.u[0]) <= tol("EXACT_PENALTY", "u_abs")
    # A tighter angle bound that the plan must violate: the soft solve takes over.
    for mpc in (fast, tight):
        mpc.update(x_max=[0.02, np.inf, 0.5, np.inf], x_min=[-0.02, -np.inf, -0.5, -np.inf])
    for _ in range(5):
        u_fast = fast.step(x, [0.0])
    ref = tight.solve(x, [0.0])
    assert ref.slack.max() > 1e-3
    assert abs(u_fast[0] - ref.u[0]) <= tol("EXACT_PENALTY", "u_abs")


def test_quadratic_slack_weight_certifies_only_the_hard_solution() -> None:
    """σ > 0: the penalty is not linear beyond the bounds, so only all-inside solves are
    certified; with active slacks the polished soft QP answers (same command as tight)."""
    fast = _pendulum_mpc(0.002, soft_quadratic=10.0)
    tight = _pendulum_mpc(
        0.002, soft_quadratic=10.0, formulation="sparse", settings=OSQPSettings.tight()
    )
    inside, outside = np.array([0.05, 0.0, 0.1, 0.0]), np.array([0.3, 0.0, 0.4, 0.0])
    for x, expect_certified in ((inside, True), (outside, False), (outside, False)):
        n_certified = fast.hard_shortcut_counts[1]
        sol, ref = fast.solve(x, [0.0]), tight.solve(x, [0.0])
        assert (fast.hard_shortcut_counts[1] > n_certified) is expect_certified
        assert (ref.slack.max() > 1e-3) is not expect_certified
        assert abs(sol.u[0] - ref.u[0]) <= tol("EXACT_PENALTY", "u_abs")
