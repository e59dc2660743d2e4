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
        # H∞ LMI optimum vs the Riccati optimum: the optimal face is degenerate (singular
        # coupling) and X, Y span decades, so Clarabel stalls (OPTIMAL_INACCURATE) short of it;
        # with the rescaled refinement solves, measured on the benchmark's random plants:
        # ≤ 1e-5 up to order 6, ≤ 1.04e-4 at order 8, 3.8e-4 on one of two order-10 plants.
        # This compares the solver's level, which is not a bound (the same LMIs in other
        # coordinates report levels from 7e-4 below to 2e-3 above the optimum on that plant);
        # the bound is diagnostics.level_proven or the certified closed loop (≈ back-off 3e-4
        # above). Discrete designs measured ≤ 1.9e-4 (order 10), kept under the same key.
        "gamma_lmi_vs_riccati_rel": 3e-4,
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
