"""The MPC benchmark's peers solve the same problem as OnlineMPC (answers, never timings)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.solver_tolerances import tol


def test_benchmark_peers_agree_with_online_mpc_on_a_short_run() -> None:
    pytest.importorskip("cvxpy", reason="cvxpy (the benchmark's peer) not installed")
    pytest.importorskip("daqp", reason="daqp (the benchmark's peer) not installed")
    from frictionlab.benchmarks.mpc import run

    res = run(horizon=10, steps=60, naive_steps=2, param_steps=30, soft_steps=0, cold_states=0)
    assert "soft_pendulum_mpc" not in res
    assert res["formulation"] == "condensed"
    assert res["qp_variables"] == 10 and res["sparse_qp_variables"] == 11 * 4 + 10
    # The parametrised cvxpy problem (built once) gives our commands, state by state.
    assert res["cvxpy_param_steps"] == 30
    assert res["cvxpy_param_max_abs_diff_u"] <= tol("OSQP_CONTROL", "u0_abs")
    assert res["fallbacks"] == 0 and res["statuses"] == {"optimal": 60}
    for key in ("speedup_vs_naive", "speedup_vs_cvxpy_param", "ratio_vs_daqp"):
        assert np.isfinite(res[key]) and res[key] > 0


def test_weight_root_reproduces_the_weight() -> None:
    from frictionlab.benchmarks.mpc import _weight_root

    M = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 0.0]])  # PSD, singular
    L = _weight_root(M)
    np.testing.assert_allclose(L.T @ L, M, atol=1e-14)


def test_soft_rows_use_the_condensed_form_and_the_peers_solve_the_same_problem() -> None:
    pytest.importorskip("cvxpy", reason="cvxpy (the benchmark's peer) not installed")
    from frictionlab.benchmarks.mpc_soft import run_soft

    soft = run_soft(steps=40, naive_steps=2, param_steps=20)
    assert soft["formulation"] == "condensed" and soft["qp_variables"] == 20 + 20 * 2
    calm, active = soft["calm"], soft["active_slacks"]
    assert calm["active_steps"] == 0 and calm["hard_shortcut_certified"] == 40
    assert active["active_steps"] >= 20  # starts outside the bounds (measured 27 of 40)
    # Against the tight solve of the same soft problem (measured: calm 1e-8 V, active 1.2e-9
    # V; the sparse real-time preset 5e-2 and 0.4 V); the parametrised cvxpy peer at eps 1e-4
    # agrees too (1.3e-6 V).
    assert calm["abs_diff_u_median"] <= tol("EXACT_PENALTY", "u_abs")
    assert calm["abs_diff_u_max"] <= tol("EXACT_PENALTY", "u_abs_calm_max")
    assert active["abs_diff_u_active_median"] <= tol("EXACT_PENALTY", "u_abs")
    for seg in (calm, active):
        assert seg["cvxpy_param_abs_diff_u_median"] <= tol("OSQP_CONTROL", "u0_abs")
        for key in ("ratio_sparse_vs_auto", "speedup_vs_naive", "speedup_vs_cvxpy_param"):
            assert np.isfinite(seg[key]) and seg[key] > 0
