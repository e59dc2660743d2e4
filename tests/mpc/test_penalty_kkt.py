"""The exact-penalty KKT check (:mod:`mpc.penalty_kkt`) and the OPTIMAL label it guards.

Known answers on problems solvable by hand and a polish that succeeds on a wrong active set (review S3, trial 171 of the double integrator). The kicked pendulum-mpc loop against cvxpy +
Clarabel on the exact soft problem, every OPTIMAL plan: :mod:`tests.mpc.test_exact_penalty_accuracy`.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from mpc import OnlineMPC, OSQPSettings, SolveStatus
from mpc.penalty_kkt import ACTIVE_TOL, PenaltyKKT
from tests.mpc.peers import cvxpy_peer
from tests.solver_tolerances import tol

INF = np.inf


def _one_row(rho: float, sigma: float = 0.0) -> PenaltyKKT:
    """``min ½u² − 3u + φ(u)``, one row ``g = 1`` (soft: ``φ = ρ d + σ d²`` beyond ``u ≤ 1``;
    hard: ``ρ = inf``)."""
    return PenaltyKKT(np.eye(1), np.eye(1), np.array([rho]), np.array([sigma]))


Q_LIN = np.array([-3.0])


def _check(kkt: PenaltyKKT, u: float, y: float, lo: float = -INF, hi: float = 1.0):
    return kkt.check(np.array([u]), Q_LIN, np.array([lo]), np.array([hi]), np.array([y]))


def test_soft_row_beyond_its_bound_needs_the_full_penalty_slope() -> None:
    """ρ = 1: the optimum is u = 2 (u − 3 + ρ = 0 beyond u = 1) with y = ρ. A multiplier below ρ
    there is not a subgradient of the penalty (stationarity may even hold with the wrong u)."""
    kkt = _one_row(1.0)
    assert _check(kkt, 2.0, 1.0).passed
    bad = _check(kkt, 2.5, 0.5)  # stationary (2.5 − 3 + 0.5 = 0) but y ∉ {ρ}
    assert bad.stationarity == 0.0 and bad.multiplier == pytest.approx(0.5)
    assert not bad.passed
    assert not _check(kkt, 2.0, 0.5).passed  # not stationary either


def test_soft_row_at_its_bound_takes_any_multiplier_in_zero_rho() -> None:
    """ρ = 3: the optimum is the kink u = 1 with y = 2 ∈ [0, ρ]; y = 2 with ρ = 1.5 is outside
    [0, ρ] (the plan u = 1 is then not optimal: u = 1.5 is)."""
    assert _check(_one_row(3.0), 1.0, 2.0).passed
    wrong = _check(_one_row(1.5), 1.0, 2.0)
    assert wrong.stationarity == 0.0 and wrong.multiplier == pytest.approx(0.5)
    assert not wrong.passed


def test_quadratic_soft_penalty_slope_grows_with_the_violation() -> None:
    """ρ = 1, σ = 0.25: beyond u = 1, u − 3 + 1 + 0.5(u − 1) = 0 gives u = 5/3, y = 4/3."""
    kkt = _one_row(1.0, 0.25)
    assert _check(kkt, 5.0 / 3.0, 4.0 / 3.0).passed
    assert not _check(kkt, 2.0, 1.0).passed  # the ℓ1 answer


def test_hard_rows_sign_by_side_and_feasibility() -> None:
    """Hard ``u ≤ 1``: optimum u = 1, y = 2 ≥ 0. A negative multiplier at the upper bound (the
    wrong side), a multiplier on an inactive row and a violated row all fail."""
    kkt = _one_row(INF)
    assert _check(kkt, 1.0, 2.0).passed
    # min ½u² + 3u on [−1, 1]: u = −1 at the lower bound, y = −2 (OSQP's sign: ≤ 0 there).
    q = np.array([3.0])

    def check(u: float, y: float):
        return kkt.check(np.array([u]), q, np.array([-1.0]), np.array([1.0]), np.array([y]))

    assert check(-1.0, -2.0).passed
    assert check(-1.0, 2.0).multiplier == pytest.approx(2.0)  # + at a lower bound
    inside = _check(kkt, 0.5, 2.5)  # stationary, but the row is inactive
    assert inside.stationarity == 0.0 and not inside.passed
    assert _check(kkt, 1.0 + 10 * ACTIVE_TOL, 2.0 - 10 * ACTIVE_TOL).primal == pytest.approx(
        10 * ACTIVE_TOL
    )
    assert not _check(kkt, 1.0 + 10 * ACTIVE_TOL, 2.0 - 10 * ACTIVE_TOL).passed


def test_a_polish_on_a_wrong_active_set_is_not_labelled_optimal(caplog) -> None:
    """Review S3 (trial 171 of the rate-bounded double integrator, reduced to two solves): the
    soft QP warm-started from x = (−45.7, −16.6), far below the bounds (every soft row in the
    wrong mode for the next state), then solved at x = (0.065, −0.002). OSQP says solved and its
    polish succeeded, but the plan is 2.6e-2 off the exact optimum (cvxpy + Clarabel): its
    stationarity residual is 8.9e-3 against a tolerance of 2.4e-6. Before the KKT check this
    plan was OPTIMAL; now the check rejects it and the dense finish (DAQP) solves the step."""
    import control

    sys_d = control.ss([[1, 0.1], [0, 1]], [[0.005], [0.1]], np.eye(2), 0, 0.1)
    kw: dict = dict(u_min=[-1], u_max=[1], du_min=[-0.3], du_max=[0.3], x_min=[-1, -0.5],
                    x_max=[1, 0.5])  # fmt: skip
    fast = OnlineMPC(sys_d, 15, np.diag([10.0, 1.0]), np.diag([0.1]), formulation="condensed", **kw)
    assert fast.settings.polishing
    fast.solve([-45.72445091, -16.6494929], np.zeros(0), u_prev=[-0.63431424])
    osqp_says: list = []
    solve = fast._workspace.solve

    def spied():
        raw = solve()
        info = fast._workspace._ext.info if fast._workspace._ext is not None else None
        polish = None if info is None else int(info.status_polish)
        osqp_says.append((raw.status, polish, float(raw.z[0])))
        return raw

    fast._workspace.solve = spied  # type: ignore[method-assign]
    # The jump from x = (−45.7, −16.6) makes this a cold step, which now goes to the dense
    # finish before ADMM (exact); the ADMM route and its KKT check are what is tested here.
    fast._is_cold = lambda x: False  # type: ignore[method-assign]
    finishes = fast.dense_finishes
    x, u_prev = np.array([0.06520109, -0.00185388]), np.array([-0.76206968])
    with caplog.at_level(logging.DEBUG, logger="mpc.online"):
        sol = fast.solve(x, np.zeros(0), u_prev=u_prev)
    _, U = cvxpy_peer(fast.spec, x, u_prev=u_prev)
    assert osqp_says[-1][0] is SolveStatus.OPTIMAL  # "solved" ...
    assert osqp_says[-1][1] in (None, 1)  # ... with a successful polish
    assert abs(osqp_says[-1][2] - U[0, 0]) > 1e-2  # ... and wrong
    # The KKT check relabels it inaccurate, and the dense finish (mpc.dense_finish) replaces
    # it by DAQP's exact plan, certified by the same check.
    assert "KKT check" in caplog.text and "optimal_inaccurate" in caplog.text
    assert fast.dense_finishes == finishes + 1
    check = fast._shortcut.last_check if fast._shortcut is not None else None
    assert check is not None and check.passed
    assert sol.status is SolveStatus.OPTIMAL
    assert abs(sol.u[0] - U[0, 0]) <= tol("OSQP", "u_abs_tight")
    # The same problem solved from a cold start is exact and passes.
    cold = OnlineMPC(sys_d, 15, np.diag([10.0, 1.0]), np.diag([0.1]), formulation="condensed", **kw)
    ref = cold.solve(x, np.zeros(0), u_prev=u_prev)
    assert ref.status is SolveStatus.OPTIMAL
    np.testing.assert_allclose(ref.U, U, atol=tol("EXACT_PENALTY", "u_abs"))
    tight = OnlineMPC(
        sys_d, 15, np.diag([10.0, 1.0]), np.diag([0.1]), settings=OSQPSettings.tight(), **kw
    )
    assert abs(tight.solve(x, np.zeros(0), u_prev=u_prev).u[0] - U[0, 0]) <= tol(
        "OSQP", "u_abs_tight"
    )


@pytest.mark.parametrize("sigma", [0.0, 0.3])
def test_compiled_check_equals_the_numpy_check(sigma: float) -> None:
    """The numba kernel and the NumPy check give the same four numbers and the same count of
    rows above their multiplier limit on random plans near and away from the rows' bounds
    (hard and soft rows, more rows than plan entries and fewer), and both fail a NaN or inf
    entry."""
    from mpc.penalty_kkt import kernel

    if kernel() is None:
        pytest.skip("numba not importable: only the NumPy check exists")
    rng = np.random.default_rng(5)
    n = 5
    for trial in range(60):
        m_hard, m_soft = (4, 6) if trial % 3 else (1, 2)  # m > n, and m < n
        A = rng.normal(size=(n, n))
        H = A @ A.T + np.eye(n)
        G = rng.normal(size=(m_hard + m_soft, n))
        rho = np.concatenate([np.full(m_hard, INF), rng.uniform(0.5, 3.0, m_soft)])
        sig = np.concatenate([np.zeros(m_hard), np.full(m_soft, sigma)])
        U, q = rng.normal(size=n), rng.normal(size=n)
        r = G @ U
        # bounds through some rows (active), others away; one-sided rows too
        u = r + rng.choice([0.0, 0.5, -0.5, INF], size=r.size)
        l = np.minimum(u, r - rng.choice([0.0, 0.5, INF], size=r.size))
        y = rng.normal(size=r.size) * rng.choice([0.0, 1.0], size=r.size)
        args = (U, q, l, u, y)
        limit = np.concatenate([np.full(m_hard, INF), rng.uniform(0.0, 1.0, m_soft)])
        fast = PenaltyKKT(H, G, rho, sig, limit).check(*args)
        slow = PenaltyKKT(H, G, rho, sig, limit, compiled=False).check(*args)
        for name in ("stationarity", "primal", "multiplier", "dual_tol"):
            assert getattr(fast, name) == pytest.approx(getattr(slow, name), rel=1e-12, abs=1e-14)
        assert fast.passed is slow.passed
        assert fast.saturated == slow.saturated == np.count_nonzero(np.abs(y) > limit)
        assert PenaltyKKT(H, G, rho, sig).check(*args).saturated == 0  # no limit given
    for bad in (np.nan, np.inf):
        U_bad = U.copy()
        U_bad[0] = bad
        assert not PenaltyKKT(H, G, rho, sig).check(U_bad, q, l, u, y).passed
        assert not PenaltyKKT(H, G, rho, sig, compiled=False).check(U_bad, q, l, u, y).passed
