"""The active-set finish of the exact-penalty QP (:mod:`mpc.active_set`) on random problems,
against cvxpy + Clarabel on the same problem written with slacks (no code shared)."""

from __future__ import annotations

import numpy as np
import pytest

from mpc.active_set import ActiveSetFinish
from mpc.penalty_kkt import PenaltyKKT
from tests.solver_tolerances import tol


def _problem(rng: np.random.Generator) -> tuple:
    n, m_hard, m_soft = 6, 4, 8
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.5 * np.eye(n)
    q = rng.normal(size=n) * 10.0
    G = rng.normal(size=(m_hard + m_soft, n))
    G /= np.linalg.norm(G, axis=1, keepdims=True)
    width = rng.uniform(0.2, 1.0, size=G.shape[0])
    centre = rng.normal(size=G.shape[0]) * 0.3
    l, u = centre - width, centre + width
    l[m_hard : m_hard + 2] = -np.inf  # one-sided soft rows
    rho = np.concatenate([np.full(m_hard, np.inf), rng.uniform(0.5, 5.0, size=m_soft)])
    return H, q, G, l, u, rho, m_hard


def _exact(H, q, G, l, u, rho, m_hard) -> tuple[np.ndarray, float]:
    import cvxpy as cp

    U = cp.Variable(H.shape[0])
    s = cp.Variable(G.shape[0] - m_hard, nonneg=True)
    r = G @ U
    cons = []
    for i in range(G.shape[0]):
        slack = 0.0 if i < m_hard else s[i - m_hard]
        if np.isfinite(u[i]):
            cons.append(r[i] <= u[i] + slack)
        if np.isfinite(l[i]):
            cons.append(r[i] >= l[i] - slack)
    cost = 0.5 * cp.quad_form(U, cp.psd_wrap(H)) + q @ U + rho[m_hard:] @ s
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return np.asarray(U.value), float(prob.value)


def _objective(H, q, G, l, u, rho, m_hard, U) -> float:
    r = G @ U
    d = np.maximum(0.0, np.maximum(r - u, l - r))[m_hard:]
    return float(0.5 * U @ H @ U + q @ U + rho[m_hard:] @ d)


def _states_of(G, l, u, U, m_hard) -> np.ndarray:
    """Row states (free 0, at upper 1, at lower 2, above 3, below 4) of a plan."""
    r = G @ U
    state = np.zeros(r.size, dtype=int)
    at = tol("CVXPY_CLARABEL_QP", "active_abs")
    state[np.abs(r - u) <= at] = 1
    state[np.abs(r - l) <= at] = 2
    soft = np.arange(r.size) >= m_hard
    state[soft & (r > u + at)] = 3
    state[soft & (r < l - at)] = 4
    return state


def test_finish_from_a_nearly_right_guess_reaches_the_exact_penalty_optimum() -> None:
    """From the row states of the optimum with two rows wrong (ADMM's guess on a transient is
    of that kind), the iteration ends on a plan that passes the KKT check and is Clarabel's
    (or better than it, within the strong-convexity bound of the objective gap); measured 20
    of 20 problems."""
    pytest.importorskip("cvxpy", reason="cvxpy (the exact peer) not installed")
    rng = np.random.default_rng(7)
    certified = 0
    for _ in range(20):
        H, q, G, l, u, rho, m_hard = problem = _problem(rng)
        U_ref, _ = _exact(*problem)
        state = _states_of(G, l, u, U_ref, m_hard)
        for i in rng.choice(G.shape[0], size=2, replace=False):  # two wrong rows
            state[i] = 0 if state[i] else (1 if i < m_hard else 3)
        result = ActiveSetFinish(H, G, rho).solve(q, l, u, state)
        if result is None:
            continue
        U, y = result
        if not PenaltyKKT(H, G, rho, np.zeros(rho.size)).check(U, q, l, u, y).passed:
            continue
        certified += 1
        j, j_ref = _objective(*problem, U), _objective(*problem, U_ref)
        assert j <= j_ref + tol("EXACT_PENALTY", "objective_rel") * max(1.0, abs(j_ref))
        lam_min = float(np.linalg.eigvalsh(H).min())
        assert np.sum((U - U_ref) ** 2) <= 2.0 * max(j_ref - j, 0.0) / lam_min + 1e-12
    assert certified >= 16


def test_a_wrong_final_active_set_does_not_pass_the_check() -> None:
    """Stopped after one change (MAX_CHANGES = 1) from all rows free, the last assignment
    is usually not optimal (measured: 13 of 15 refused): whatever it is, the KKT check passes
    it only if it is the optimum (objective equal to Clarabel's)."""
    pytest.importorskip("cvxpy", reason="cvxpy (the exact peer) not installed")
    import mpc.active_set as active_set

    rng = np.random.default_rng(11)
    refused = 0
    mp = pytest.MonkeyPatch()
    mp.setattr(active_set, "MAX_CHANGES", 1)
    try:
        for _ in range(15):
            H, q, G, l, u, rho, _ = problem = _problem(rng)
            result = ActiveSetFinish(H, G, rho).solve(q, l, u, np.zeros(G.shape[0], dtype=int))
            if result is None:
                continue
            U, y = result
            check = PenaltyKKT(H, G, rho, np.zeros(rho.size)).check(U, q, l, u, y)
            _, j_ref = _exact(*problem)
            if check.passed:
                assert _objective(*problem, U) <= j_ref + tol(
                    "EXACT_PENALTY", "objective_rel_loose"
                ) * max(1.0, abs(j_ref))
            else:
                refused += 1
    finally:
        mp.undo()
    assert refused >= 5
