"""The sparse peer of ``formulation="auto"`` with soft bounds (mpc.sparse_peer).

Built on first need or by ``warm_up()`` (not at setup), updates made before the build replayed
on it, one build across threads; its plans OPTIMAL only when they pass the exact-penalty KKT
check with their multipliers mapped onto the condensed rows. Problems: the review double
integrator of ``test_cold_soft_solves`` (two-sided soft |v| ≤ 0.5, |u| ≤ 1, |Δu| ≤ 0.3) and a
variant with a one-sided soft bound and no rate bounds (rows dropped on both sides of the map).
"""

from __future__ import annotations

import dataclasses
import threading
import time

import control
import numpy as np
import pytest

from mpc import CommandSource, MPCController, OnlineMPC, OSQPSettings, SolveStatus
from mpc.sparse_peer import SparsePeer
from tests.mpc.peers import cvxpy_peer
from tests.solver_tolerances import tol

DT = 0.1


def _review_mpc(one_sided: bool = False, **kw: object) -> OnlineMPC:
    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([[0.5 * DT**2], [DT]])
    sys_d = control.ss(A, B, np.eye(2), np.zeros((2, 1)), DT)
    bounds: dict[str, object] = (
        dict(x_min=-np.inf, x_max=[np.inf, 0.5])
        if one_sided
        else dict(du_min=-0.3, du_max=0.3, x_min=[-np.inf, -0.5], x_max=[np.inf, 0.5])
    )
    return OnlineMPC(
        sys_d, 15, np.diag([10.0, 1.0]), [[0.1]], u_min=-1, u_max=1, soft_penalty=50.0,
        **bounds, **kw,
    )  # fmt: skip


def _states(n: int) -> list[tuple[np.ndarray, float]]:
    rng = np.random.default_rng(0)
    return [(rng.uniform([-3, -0.8], [3, 0.8]), float(rng.uniform(-1, 1))) for _ in range(n)]


def _peer_only(one_sided: bool) -> OnlineMPC:
    """An auto MPC whose condensed solves rarely finish (5 ADMM iterations, no dense finish),
    with a tight, polished peer: most steps are the peer's."""
    m = _review_mpc(
        one_sided,
        settings=OSQPSettings.control("condensed", soft_state_bounds=True, max_iter=5),
    )
    m._dense_finish = None
    m.warm_up()
    assert m._sparse_peer is not None
    m._sparse_peer.get().update_settings(OSQPSettings.tight())
    return m


def test_peer_is_built_on_first_need_not_at_setup() -> None:
    """Setup builds no peer; a warm loop the condensed path solves never builds it; warm_up()
    builds it once (the second call has nothing to do)."""
    m = _review_mpc()
    assert m.formulation == "condensed" and not m.sparse_peer_built
    x = np.array([-2.0, 0.3])
    for _ in range(20):
        sol = m.solve(x)
        assert sol.status is SolveStatus.OPTIMAL
        x = m.spec.A @ x + m.spec.B @ sol.u
    assert not m.sparse_peer_built and m.sparse_peer_solves == 0
    assert m.warm_up() > 0.0 and m.sparse_peer_built
    assert m.warm_up() == 0.0
    assert not _review_mpc(formulation="condensed").sparse_peer_built  # none without auto
    assert _review_mpc(formulation="condensed").warm_up() == 0.0


def test_updates_before_the_build_are_replayed_on_the_peer() -> None:
    """A weight and a penalty change made before the peer exists: the peer built afterwards
    solves the changed problem (its commands match cvxpy+Clarabel on the changed spec)."""
    m = _peer_only_after(lambda mpc: mpc.update(R=[[0.5]], soft_penalty=80.0))
    spec = m.spec
    assert spec.soft_penalty[1] == 80.0
    checked = 0
    for x0, up in _states(6):
        before = m.sparse_peer_solves
        sol = m.solve(x0, u_prev=[up])
        if m.sparse_peer_solves > before and sol.status is SolveStatus.OPTIMAL:
            u_ref = cvxpy_peer(spec, x0, u_prev=np.array([up]))[1][0, 0]
            assert abs(sol.u[0] - u_ref) <= tol("OSQP", "u_abs_tight")
            checked += 1
    assert checked >= 3


def _peer_only_after(change: object) -> OnlineMPC:
    m = _review_mpc(settings=OSQPSettings.control("condensed", soft_state_bounds=True, max_iter=5))
    m._dense_finish = None
    assert callable(change)
    change(m)
    assert not m.sparse_peer_built
    m.warm_up()
    assert m._sparse_peer is not None
    m._sparse_peer.get().update_settings(OSQPSettings.tight())
    return m


@pytest.mark.parametrize("one_sided", [False, True])
def test_exact_peer_plans_pass_the_condensed_kkt_check(one_sided: bool) -> None:
    """Tight polished peer solves, multipliers mapped onto the condensed rows: every step the
    peer solves passes the exact-penalty KKT check (OPTIMAL), and its command matches
    cvxpy+Clarabel. A wrong row map would fail stationarity (inaccurate)."""
    m = _peer_only(one_sided)
    checked = 0
    for x0, up in _states(12):
        before = m.sparse_peer_solves
        sol = m.solve(x0, u_prev=[up])
        if m.sparse_peer_solves == before:
            continue
        assert sol.source is CommandSource.QP and sol.status is SolveStatus.OPTIMAL
        u_ref = cvxpy_peer(m.spec, x0, u_prev=np.array([up]))[1][0, 0]
        assert abs(sol.u[0] - u_ref) <= tol("OSQP", "u_abs_tight")
        checked += 1
    assert checked >= 3


def test_a_wrong_peer_plan_labelled_optimal_is_inaccurate() -> None:
    """The peer returns OPTIMAL with a plan moved off the optimum (as a polish on a wrong
    active set would, review S3): the check relabels it OPTIMAL_INACCURATE; the command stays
    finite and within |u| ≤ 1."""
    m = _peer_only(False)
    assert m._sparse_peer is not None
    peer = m._sparse_peer.get()
    solve = peer.solve

    def wrong(*args: object, **kw: object):  # type: ignore[no-untyped-def]
        sol = solve(*args, **kw)  # type: ignore[arg-type]
        return dataclasses.replace(sol, U=sol.U + 2e-2, status=SolveStatus.OPTIMAL)

    peer.solve = wrong  # type: ignore[method-assign]
    seen = 0
    for x0, up in _states(6):
        before = m.sparse_peer_solves
        sol = m.solve(x0, u_prev=[up])
        if m.sparse_peer_solves > before and sol.source is CommandSource.QP:
            assert sol.status is SolveStatus.OPTIMAL_INACCURATE
            assert np.isfinite(sol.u).all() and abs(sol.u[0]) <= 1.0
            seen += 1
    assert seen >= 3


def test_mpc_controller_reset_builds_the_peer_off_the_clock() -> None:
    """MPCController construction leaves it lazy; reset() (what hw_io's runner calls before its
    warm-up and arming) builds it, so the loop's first peer solve costs no setup."""
    m = _review_mpc()
    c = MPCController(m, output_matrix=np.eye(2))
    assert not m.sparse_peer_built
    c.reset()
    assert m.sparse_peer_built
    assert c.warm_up() == 0.0


def test_concurrent_first_use_builds_once() -> None:
    """Two threads asking for an unbuilt peer at once get the same object from one build."""
    calls: list[int] = []

    def build(settings: OSQPSettings) -> OnlineMPC:
        calls.append(1)
        time.sleep(0.05)  # widen the race window
        return _review_mpc(formulation="sparse", settings=settings)

    peer = SparsePeer(build, OSQPSettings(), "race")
    got: list[OnlineMPC] = []
    threads = [threading.Thread(target=lambda: got.append(peer.get())) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and len(got) == 2 and got[0] is got[1]
