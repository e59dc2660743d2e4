"""Per-solver tolerances used by every solver regression test: one table, one place.

A cvxpy/Clarabel/OSQP upgrade that changes an answer by more than these fails the tests.
The values are relative unless the key says ``abs``.
"""

from __future__ import annotations

TOLERANCES: dict[str, dict[str, float]] = {
    # Interior-point SDP solves: gamma to ~1e-6 relative on well-scaled problems.
    "CLARABEL": {
        "gamma_rel": 1e-4,
        "h2_rel": 1e-4,
        "certificate_rel": 1e-3,
        "lmi_eig_abs": 1e-7,
        # LMI eigenvalues relative to the matrix norm: solver residuals scale with X, Y, and
        # mapping them back from balanced coordinates amplifies rounding by cond(T)^2.
        "lmi_eig_rel": 1e-8,
        # H∞ LMI level vs the Riccati optimum, the goal (1e-4).  Compared as the level
        # the design's X, Y *prove* (diagnostics.level_proven, an upper bound, so the check is
        # one-sided: 0 ≤ proven/γ_Riccati − 1 ≤ this), after the re-centred level solve.
        # Measured (the tests' plants): continuous SGC7 3.3e-6, S&P 2.11 4.7e-6, random order
        # 4-10 ≤ 2.0e-6 (benchmark seeds ≤ 7.8e-6); discrete SGC7 Tustin 0.05 s / ZOH 0.05 s
        # 1.5e-5, random_plant(5, 3) ZOH 3.0e-7, ZOH random MIMO with D11, D22 ≠ 0 5.6e-5; the
        # discrete benchmark's ZOH random plants of order 4-10 ≤ 6.6e-5 (the largest, order 4).  The solver's own level equals the
        # proven one on all of these (it is not a bound in general: before re-centring, the
        # stalled solves reported levels from 7e-4 below to 2e-3 above the optimum).
        "gamma_lmi_vs_riccati_rel": 1e-4,
        # Relative duality gap of the rebuild's margin objective (tol_gap 1e-6 on t ~ 1e-2):
        # the recomputed λ_min of the closed-loop Lyapunov matrix vs the solver's margin t.
        "rebuild_margin_rel": 1e-4,
        # mixed_h2_hinf's H∞ bound with no H2 channel vs SGC Example 7's published 9.508
        # (3 decimals, ±5e-4): the mixed LMIs are solved once, without re-centring.
        "mixed_hinf_bound_vs_published_abs": 2e-3,
    },
    # First-order conic solver: much looser.
    "SCS": {
        "gamma_rel": 5e-3,
        "h2_rel": 5e-3,
        "certificate_rel": 1e-2,
        "lmi_eig_abs": 1e-4,
        "lmi_eig_rel": 1e-5,
        "gamma_lmi_vs_riccati_rel": 5e-3,
    },
    # SLICOT SB10DD: the recomputed norm of its controller vs our Riccati optimum, when it
    # certifies.  The benchmark bisects SB10DD's level to 1e-6 relative; measured on its ZOH
    # plants (SGC7, random order 4-10): ≤ 5.9e-7.
    "SLICOT": {"gamma_certified_vs_riccati_rel": 1e-5},
    # QP (MPC) solvers.
    "OSQP": {
        "u_abs": 1e-4,
        "cost_rel": 1e-4,
        "u_abs_tight": 1e-6,
        # Predicted states and slacks of two tight solves of one problem in two forms (sparse
        # vs condensed, OSQPSettings.tight at eps 1e-7-1e-10, polished) [state units]: the
        # model's response to plans equal to u_abs_tight, with |A| ≈ 1 over the horizon.
        "x_abs_tight": 1e-6,
        # A slack of a tight solve (eps 1e-10, polished) that counts as zero (inactive).
        "slack_zero_abs": 1e-9,
        # A row of a polished tight solve at its bound (the polish solves the active rows as
        # equalities, so only rounding remains) [row units].
        "active_abs_polished": 1e-9,
        # Two runs of the same OSQP problem whose inputs differ by rounding (1e-14): OSQP's
        # termination test may flip and stop one iteration apart, so the commands differ at
        # the solver's accuracy: the bound the fused-observer test had since 050d327.
        "u_abs_rounding_flip": 1e-6,
        # The cost of a tight solve whose exact cost is 0 (the plan follows the target; the
        # output-regulation problem of test_input_target_gain) [cost units].
        "cost_zero_abs": 1e-8,
    },
    # OnlineMPC's soft condensed path (mpc.exact_penalty, mpc.dense_finish): commands it labels
    # OPTIMAL passed the exact-penalty KKT check (mpc.penalty_kkt: rows at a bound within
    # ACTIVE_TOL = 1e-6 input units, multipliers and stationarity to 1e-6 relative), so they
    # are compared with an exact peer (OSQP tight or cvxpy+Clarabel) to that 1e-6.  Measured:
    # 2e-7 V max on the kicked pendulum-mpc loop, 7e-8 on the review double integrator.
    "EXACT_PENALTY": {
        "u_abs": 1e-6,
        # Slacks of certified plans vs a tight solve's [state units] (same 1e-6 rows).
        "slack_abs": 1e-6,
        # Slacks of certified plans vs the penalty's distance of the peer's plan, recomputed
        # by simulation: the certificate's primal residual (≤ 1e-6 on unit rows) is met with
        # margin on the pendulum (the bound test_exact_penalty_accuracy had before this table).
        "slack_abs_vs_rollout": 1e-8,
        # Reported cost (the soft objective of the plan) vs cvxpy+Clarabel's, relative.
        "cost_rel_vs_cvxpy": 1e-8,
        # Cost of certified plans vs a tight OSQP solve's, relative.
        "cost_rel_vs_tight": 1e-9,
        # A plan's soft objective may not exceed the exact peer's by more than this (relative):
        # both are scored by the same simulation, so only its rounding is allowed.
        "objective_rel": 1e-10,
        # The active-set finish against Clarabel when stopped after one change: rounding of
        # the objective over a 3x larger spread of random problems (test_active_set).
        "objective_rel_loose": 1e-9,
        # Largest command error of a calm warm loop (every step certified): measured 6.3e-7 V;
        # the median is held to u_abs.
        "u_abs_calm_max": 1e-5,
        # Largest error of the few inaccurate steps after a kick (budget-limited ADMM, labelled
        # OPTIMAL_INACCURATE, not certified): worst 2.6e-6 V on the kicked test loop since
        # c0287d4 (2.1 V before); the bound leaves room for OSQP's iterates to change.
        "u_abs_transient_max": 1e-3,
    },
    # OSQP with the MPC real-time preset (eps 1e-4, no polish, cold start): residual-based
    # termination bounds the cost only loosely (1.7e-4 relative measured on MPT3).
    "OSQP_CONTROL": {"u0_abs": 1e-3, "cost_rel": 1e-3},
    "DAQP": {
        "u_abs": 1e-8,
        "cost_rel": 1e-8,
        # The explicit law (region table from DAQP's active sets) vs DAQP's online solve:
        # both exact to rounding.
        "explicit_u_abs": 1e-9,
        # Chebyshev radii of the LP by DAQP vs scipy's HiGHS (mpc.chebyshev) [m of θ].
        "chebyshev_radius_abs": 1e-9,
    },
    "CVXPY_CLARABEL_QP": {
        "u_abs": 1e-6,
        "cost_rel": 1e-6,
        # With Clarabel at 1e-12 (tests.mpc.peers) vs OSQPSettings.tight() (eps 1e-10,
        # polished) on the soft pendulum problem: plan [V] and cost (relative).
        "u_abs_vs_osqp_tight": 1e-7,
        "cost_rel_vs_osqp_tight": 1e-9,
        # A row of Clarabel's plan at 1e-12 counts as at its bound within this [row units].
        "active_abs": 1e-7,
    },
}


def tol(solver: str, key: str) -> float:
    """Return the tolerance ``key`` for ``solver`` (upper-case solver name)."""
    try:
        return TOLERANCES[solver.upper()][key]
    except KeyError as exc:
        raise KeyError(f"no tolerance {key!r} for solver {solver!r}; add it to {__file__}") from exc
