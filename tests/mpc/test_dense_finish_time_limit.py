"""The DAQP dense finish honours ``time_limit_s`` (mpc.dense_finish, mpc.OnlineMPC).

A random strictly convex QP (60 variables, 150 two-sided rows, seed 0) takes DAQP 110
iterations (~1 ms here); its clock is read between iterations, so a 1e-7 s budget stops it
(measured after 32 iterations). The OnlineMPC test gives the finish a stand-in that uses the
whole budget it is handed, as a time-limited DAQP solve does, so the outcome is deterministic.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from mpc import CommandSource, OSQPSettings, SolveStatus
from mpc.dense_finish import DenseSoftFinish
from mpc.errors import InvalidParameter
from tests.mpc.test_sparse_peer import _review_mpc, _states
from tests.solver_tolerances import tol


def _random_qp() -> tuple[DenseSoftFinish, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    n, m = 60, 150
    M = rng.standard_normal((n, n))
    H = M @ M.T + np.eye(n)
    A = rng.standard_normal((m, n))
    q = 100.0 * rng.standard_normal(n)
    finish = DenseSoftFinish(sp.csc_matrix(np.triu(H)), sp.csc_matrix(A))
    return finish, H, A, q, np.ones(m)


def test_daqp_stops_at_its_time_limit_and_says_so() -> None:
    """1e-7 s: no plan, last_time_limited. No limit: the optimum (cvxpy+Clarabel agrees)."""
    import cvxpy as cp

    finish, H, A, q, b = _random_qp()
    assert finish.solve(q, -b, b, time_limit_s=1e-7) is None
    assert finish.last_time_limited
    result = finish.solve(q, -b, b)
    assert result is not None and not finish.last_time_limited
    z = cp.Variable(q.size)
    cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(H)) + q @ z), [cp.abs(A @ z) <= b]).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12
    )  # fmt: skip
    np.testing.assert_allclose(result[0], z.value, atol=tol("CVXPY_CLARABEL_QP", "u_abs"))


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan")])
def test_time_limit_must_be_positive(bad: float) -> None:
    finish, _, _, q, b = _random_qp()
    with pytest.raises(InvalidParameter, match="time_limit_s"):
        finish.solve(q, -b, b, time_limit_s=bad)


def test_online_mpc_reports_a_time_limited_finish() -> None:
    """Soft condensed MPC with a 50 ms budget whose ADMM stops at 5 iterations: the finish gets
    what is left (0 < budget ≤ 50 ms); when it uses it up, the step is TIME_LIMIT, the sparse
    peer gets no time, and the command is the fallback's: finite, within |u| ≤ 1."""
    limit = 0.05
    m = _review_mpc(settings=OSQPSettings.control(
        "condensed", soft_state_bounds=True, max_iter=5, time_limit_s=limit))  # fmt: skip
    finish = m._dense_finish
    assert finish is not None
    budgets: list[float | None] = []

    def uses_the_budget(q, l, u, *, time_limit_s=None):  # type: ignore[no-untyped-def]
        budgets.append(time_limit_s)
        # All of it and a little more, as DAQP stopped by its clock between iterations.
        finish.last_time_s = 1.01 * float(time_limit_s)
        finish.last_time_limited = True
        return None

    finish.solve = uses_the_budget  # type: ignore[method-assign]
    timed_out = 0
    for x0, up in _states(10):
        calls = len(budgets)
        sol = m.solve(x0, u_prev=[up])
        assert np.isfinite(sol.u).all() and abs(sol.u[0]) <= 1.0
        if len(budgets) > calls and sol.status is SolveStatus.TIME_LIMIT:
            assert sol.source in (CommandSource.SHIFTED_PLAN, CommandSource.LQR)
            timed_out += 1
    assert budgets and all(b is not None and 0.0 < b <= limit for b in budgets)
    assert timed_out >= 3 and m.dense_finish_time_limits == len(budgets)
    assert m.sparse_peer_solves == 0 and not m.sparse_peer_built  # nothing left for it
