"""Cold soft-bounded solves of the condensed form (review: MAX_ITER where sparse solves).

The reviewer's problem: a double integrator (dt = 0.1 s, N = 15, Q = diag(10, 1), R = 0.1,
|u| ≤ 1, |Δu| ≤ 0.3, soft |v| ≤ 0.5 with ρ = 50) from 20 seeded random states and previous
inputs, one controller for all (each solve starts from an unrelated state). Before the dense
finish (mpc.dense_finish) the default ``formulation="auto"`` (condensed) fell back on 10 of 20
and the sparse form on 7 (5 fallbacks, 2 inaccurate), commands up to 0.6 from cvxpy+Clarabel.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from mpc import CommandSource, OnlineMPC, OSQPSettings, SolveStatus
from tests.mpc.peers import cvxpy_peer
from tests.solver_tolerances import tol

DT = 0.1


def _review_mpc(**kw: object) -> OnlineMPC:
    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([[0.5 * DT**2], [DT]])
    sys_d = control.ss(A, B, np.eye(2), np.zeros((2, 1)), DT)
    return OnlineMPC(
        sys_d, 15, np.diag([10.0, 1.0]), [[0.1]], u_min=-1, u_max=1, du_min=-0.3, du_max=0.3,
        x_min=[-np.inf, -0.5], x_max=[np.inf, 0.5], soft_penalty=50.0, **kw,
    )  # fmt: skip


def _states(n: int = 20) -> list[tuple[np.ndarray, float]]:
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        x0 = rng.uniform([-3, -0.8], [3, 0.8])
        out.append((x0, float(rng.uniform(-1, 1))))
    return out


@pytest.fixture(scope="module")
def references() -> list[float]:
    spec = _review_mpc(formulation="sparse").spec
    return [float(cvxpy_peer(spec, x0, u_prev=np.array([up]))[1][0, 0]) for x0, up in _states()]


def test_auto_solves_every_cold_state_exactly(references: list[float]) -> None:
    """Default settings (400 iterations): 20 of 20 OPTIMAL from the QP, each within
    OSQP u_abs_tight of cvxpy+Clarabel (measured max 7e-8). Every state is a jump from the
    last plan's prediction (the first has none), so after the hard attempt the DAQP finish
    goes first (measured 19 of 20; the 20th, a small jump, finished after ADMM)."""
    m = _review_mpc()
    assert m.formulation == "condensed"
    for (x0, up), u_ref in zip(_states(), references, strict=True):
        sol = m.solve(x0, u_prev=[up])
        assert sol.source is CommandSource.QP and sol.status is SolveStatus.OPTIMAL
        assert abs(sol.u[0] - u_ref) <= tol("OSQP", "u_abs_tight")
    assert m.cold_finishes >= 15


def test_warm_loop_from_beyond_the_bound_keeps_the_admm_route() -> None:
    """A closed loop from v = 0.6 (beyond |v| ≤ 0.5): only the first step is cold (no plan
    yet); the other 59 predict their state exactly and take the hard attempt (measured 55
    certified) or the polished ADMM solve (4 of those finished by DAQP); every step is
    OPTIMAL and the hard attempts certify most steps."""
    m = _review_mpc()
    x = np.array([-2.0, 0.6])
    for _ in range(60):
        sol = m.solve(x)
        assert sol.status is SolveStatus.OPTIMAL and sol.source is CommandSource.QP
        x = m.spec.A @ x + m.spec.B @ sol.u
    assert m.cold_finishes == 1 and m.hard_shortcut_counts[1] >= 50


def test_long_budget_state_of_the_review_is_exact() -> None:
    """mpc_condensed_maxiter.py: eps 1e-8 and 20 000 iterations stopped at MAX_ITER and
    returned the LQR fallback; cvxpy+Clarabel gives u = 1.0 (the upper bound)."""
    m = _review_mpc(settings=OSQPSettings.control(
        "condensed", soft_state_bounds=True, max_iter=20000, eps_abs=1e-8, eps_rel=1e-8))  # fmt: skip
    x0, up = np.array([-2.90083419, 0.50123238]), 0.8255111545554434
    sol = m.solve(x0, u_prev=[up])
    assert sol.source is CommandSource.QP and sol.status is SolveStatus.OPTIMAL
    u_ref = cvxpy_peer(m.spec, x0, u_prev=np.array([up]))[1][0, 0]
    assert abs(sol.u[0] - u_ref) <= tol("OSQP", "u_abs_tight")


def test_auto_hands_unfinished_steps_to_the_sparse_peer(references: list[float]) -> None:
    """Without the dense finish, every step the condensed solve cannot use goes to the sparse
    peer before any fallback plan, so "auto" falls back no more often than the sparse form
    alone (measured 4 and 5 of 20; the two warm-start from different earlier solves, so not
    on the same states), and its OPTIMAL commands match cvxpy+Clarabel within OSQP u_abs."""
    auto = _review_mpc()
    auto._dense_finish = None
    sparse = _review_mpc(formulation="sparse")
    fallbacks = {"auto": 0, "sparse": 0}
    for (x0, up), u_ref in zip(_states(), references, strict=True):
        a = auto.solve(x0, u_prev=[up])
        s = sparse.solve(x0, u_prev=[up])
        fallbacks["auto"] += a.source is not CommandSource.QP
        fallbacks["sparse"] += s.source is not CommandSource.QP
        if a.status is SolveStatus.OPTIMAL:
            assert abs(a.u[0] - u_ref) <= tol("OSQP", "u_abs")
    assert fallbacks["auto"] <= fallbacks["sparse"]
    assert auto.sparse_peer_solves >= 5  # measured 13
