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
    "OSQP": {"u_abs": 1e-4, "cost_rel": 1e-4, "u_abs_tight": 1e-6},
    # OSQP with the MPC real-time preset (eps 1e-4, no polish, cold start): residual-based
    # termination bounds the cost only loosely (1.7e-4 relative measured on MPT3).
    "OSQP_CONTROL": {"u0_abs": 1e-3, "cost_rel": 1e-3},
    "DAQP": {"u_abs": 1e-8, "cost_rel": 1e-8},
    "CVXPY_CLARABEL_QP": {"u_abs": 1e-6, "cost_rel": 1e-6},
}


def tol(solver: str, key: str) -> float:
    """Return the tolerance ``key`` for ``solver`` (upper-case solver name)."""
    try:
        return TOLERANCES[solver.upper()][key]
    except KeyError as exc:
        raise KeyError(f"no tolerance {key!r} for solver {solver!r}; add it to {__file__}") from exc
