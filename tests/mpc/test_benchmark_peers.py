"""The MPC benchmark's peers solve the same problem as OnlineMPC (answers, never timings)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.solver_tolerances import tol


def test_benchmark_peers_agree_with_online_mpc_on_a_short_run() -> None:
    pytest.importorskip("cvxpy", reason="cvxpy (the benchmark's peer) not installed")
    pytest.importorskip("daqp", reason="daqp (the benchmark's peer) not installed")
    from frictionlab.benchmarks.mpc import run

    res = run(horizon=10, steps=60, naive_steps=2, param_steps=30)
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
