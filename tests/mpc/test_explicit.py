"""ExplicitMPC: MPT3 reference, agreement with OnlineMPC, save/load, outside-region fallback."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from mpc import CommandSource, OnlineMPC, OSQPSettings, RegionTableError, SolveStatus
from mpc.explicit import ExplicitMPC
from mpc.mpqp import ExplorationStatus
from mpc.point_location import RegionTable
from tests.mpc.models import (
    cart_pendulum,
    double_integrator,
    explicit_cart_pendulum,
    mpt3_explicit,
)
from tests.mpc.peers import daqp_peer
from tests.solver_tolerances import tol

PENDULUM_BOX = (np.array([-0.25, -1.5, -0.5, -1.0]), np.array([0.25, 1.5, 0.5, 1.0]))


@pytest.fixture()
def mpt3_law() -> ExplicitMPC:
    law = mpt3_explicit()
    law.reset()
    return law


@pytest.fixture(scope="module")
def pendulum_explicit() -> ExplicitMPC:
    return explicit_cart_pendulum(6, PENDULUM_BOX, ([-0.3], [0.3]))


def test_mpt3_first_move_and_complete_partition(mpt3_law: ExplicitMPC) -> None:
    sol = mpt3_law.solve(np.array([4.0, 0.0]))
    assert sol.status is SolveStatus.OPTIMAL
    assert sol.u[0] == pytest.approx(-1.0, abs=1e-4)  # MPT3: U = [−1, −1, 0.1393, …]
    assert mpt3_law.exploration_status is ExplorationStatus.COMPLETE
    assert mpt3_law.n_regions > 1


def _feasible_states(spec_mpc: ExplicitMPC, lo: np.ndarray, hi: np.ndarray, n: int) -> list:
    import daqp

    cqp = spec_mpc.condensed
    rng = np.random.default_rng(7)
    out = []
    while len(out) < n:
        x = rng.uniform(lo, hi)
        theta = cqp.theta(x)
        b = cqp.w + cqp.S @ theta
        *_, flag, _ = daqp.solve(cqp.H, cqp.F @ theta, cqp.G, b, np.full(b.size, -1e30))
        if flag == 1:
            out.append(x)
    return out


def test_mpt3_explicit_matches_exact_peer_on_random_feasible_states(
    mpt3_law: ExplicitMPC,
) -> None:
    states = _feasible_states(mpt3_law, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 60)
    for x in states:
        sol = mpt3_law.solve(x)
        assert sol.status is SolveStatus.OPTIMAL, x
        _, U = daqp_peer(mpt3_law.spec, x)
        assert sol.u[0] == pytest.approx(U[0, 0], abs=tol("DAQP", "u_abs") * 100)


def test_pendulum_explicit_matches_online_mpc(pendulum_explicit: ExplicitMPC) -> None:
    """max |u_explicit − u_online| ≤ 1e-6 on random states and references (OSQP tight)."""
    online = OnlineMPC(
        cart_pendulum(),
        6,
        np.diag([10.0, 1.0, 10.0, 1.0]),
        0.01,
        u_min=-20,
        u_max=20,
        tracked_outputs=[1],
        settings=OSQPSettings.tight(),
    )
    rng = np.random.default_rng(3)
    diffs = []
    saturated = 0
    for _ in range(80):
        x = rng.uniform(*PENDULUM_BOX)
        r = rng.uniform(-0.3, 0.3, size=1)
        u_e = pendulum_explicit.step(x, r)
        u_o = online.step(x, r)
        diffs.append(float(np.max(np.abs(u_e - u_o))))
        saturated += int(abs(u_o[0]) > 20 - 1e-6)
    assert max(diffs) <= tol("OSQP", "u_abs_tight")
    assert saturated > 5  # the sample exercises the constrained regions too
    assert pendulum_explicit.statistics().source_counts == {"qp": 80}


def test_save_load_roundtrip(pendulum_explicit: ExplicitMPC, tmp_path: Path) -> None:
    path = pendulum_explicit.save(tmp_path / "table.npz")
    loaded = ExplicitMPC.load(path)
    assert loaded.n_regions == pendulum_explicit.n_regions
    rng = np.random.default_rng(11)
    for _ in range(20):
        x, r = rng.uniform(*PENDULUM_BOX), rng.uniform(-0.3, 0.3, size=1)
        np.testing.assert_array_equal(loaded.step(x, r), pendulum_explicit.step(x, r))
    np.testing.assert_allclose(loaded.spec.P_N, pendulum_explicit.spec.P_N)
    np.testing.assert_array_equal(loaded.table.adjacency, pendulum_explicit.table.adjacency)
    np.testing.assert_array_equal(
        loaded.table.adjacency_starts, pendulum_explicit.table.adjacency_starts
    )


def test_save_load_keeps_the_bounding_boxes(tmp_path: Path) -> None:
    law = mpt3_explicit()
    t = law.table
    gridded = ExplicitMPC(
        law.spec, A=t.A, b=t.b, starts=t.starts, K=t.K, k=t.k, theta_min=law.theta_min,
        theta_max=law.theta_max, offline_s=law.offline_s,
        exploration_status=law.exploration_status,
        bounding_boxes=RegionTable(t.A, t.b, t.starts, t.K, t.k, grid=True).bounding_boxes,
    )  # fmt: skip
    assert gridded.table.grid is not None
    loaded = ExplicitMPC.load(gridded.save(tmp_path / "gridded.npz"))
    assert loaded.table.bounding_boxes is not None and loaded.table.grid is not None
    np.testing.assert_array_equal(loaded.table.grid.cell_regions, gridded.table.grid.cell_regions)


def test_load_rejects_bad_files(tmp_path: Path) -> None:
    with pytest.raises(RegionTableError, match="no region table"):
        ExplicitMPC.load(tmp_path / "missing.npz")
    bogus = tmp_path / "bogus.npz"
    np.savez(bogus, meta=np.array('{"format": "something else"}'))
    with pytest.raises(RegionTableError, match="format"):
        ExplicitMPC.load(bogus)


def test_outside_regions_falls_back_to_saturated_lqr(pendulum_explicit: ExplicitMPC) -> None:
    pendulum_explicit.reset()
    sol = pendulum_explicit.solve(np.array([0.6, 0.0, 0.0, 0.0]), [0.0])  # α beyond the box
    assert sol.status is SolveStatus.OUTSIDE_REGIONS
    assert sol.source is CommandSource.LQR and sol.region == -1
    assert np.isfinite(sol.u).all() and abs(sol.u[0]) <= 20.0
    assert pendulum_explicit.events[-1].status is SolveStatus.OUTSIDE_REGIONS


def test_outside_regions_without_lqr_law_is_labelled_steady_input() -> None:
    """A harmonic exosystem in the state (no input reaches it): no LQR law, so the
    outside-regions law is the saturated steady input and says so."""
    c, s = np.cos(0.3), np.sin(0.3)
    A = np.block(
        [
            [np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0, 0.0], [0.1, 0.0]])],
            [np.zeros((2, 2)), np.array([[c, s], [-s, c]])],
        ]
    )
    B = np.array([[0.005], [0.1], [0.0], [0.0]])
    model = control.ss(A, B, np.eye(4), np.zeros((4, 1)), 0.1)
    empc = ExplicitMPC.build(
        model,
        3,
        np.diag([1.0, 0.1, 0.0, 0.0]),
        0.1,
        terminal=np.diag([10.0, 1.0, 0.0, 0.0]),
        u_min=-2.0,
        u_max=2.0,
        x_explore_min=[-1.0] * 4,
        x_explore_max=[1.0] * 4,
    )
    assert empc.spec.lqr is None
    sol = empc.solve(np.array([3.0, 0.0, 0.0, 0.0]))  # beyond the explored box
    assert sol.status is SolveStatus.OUTSIDE_REGIONS
    assert sol.source is CommandSource.STEADY_INPUT
    np.testing.assert_array_equal(sol.u, np.clip(empc.target.u_s, -2.0, 2.0))


def test_soft_constraints_rejected() -> None:
    from mpc import InvalidParameter

    with pytest.raises(InvalidParameter, match="hard"):
        ExplicitMPC.build(
            double_integrator(),
            3,
            np.eye(2),
            1.0,
            x_min=-5,
            x_max=5,
            state_constraints="soft",
            x_explore_min=[-1, -1],
            x_explore_max=[1, 1],
        )


def test_outside_regions_warns_once_per_excursion(
    pendulum_explicit: ExplicitMPC, caplog: pytest.LogCaptureFixture
) -> None:
    """Every fallback step is an event; the warning (θ formatted, ~0.5 ms) comes once."""
    pendulum_explicit.reset()
    outside, inside = np.array([0.6, 0.0, 0.0, 0.0]), np.zeros(4)
    with caplog.at_level("WARNING", logger="mpc.explicit"):
        for x in (outside, outside, outside, inside, outside, outside):
            pendulum_explicit.step(x, [0.0])
    warnings = [r for r in caplog.records if "outside every region" in r.getMessage()]
    assert len(warnings) == 2
    assert len(pendulum_explicit.events) == 5


def test_rate_bounded_table_matches_exact_peer_with_u_prev_in_theta() -> None:
    """θ = (x, u_prev): double integrator, N = 4, |u| ≤ 1, |Δu| ≤ 0.3 (Δu of u_0 from u_prev)."""
    law = ExplicitMPC.build(
        double_integrator(), 4, np.eye(2), 1.0, u_min=-1, u_max=1, du_min=-0.3, du_max=0.3,
        x_explore_min=[-3, -3], x_explore_max=[3, 3],
    )  # fmt: skip
    assert law.n_theta == 3 and law.exploration_status is ExplorationStatus.COMPLETE
    rng = np.random.default_rng(12)
    for _ in range(100):
        x, u_prev = rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 1)
        sol = law.solve(x, u_prev=u_prev)
        assert sol.status is SolveStatus.OPTIMAL, (x, u_prev)
        _, U = daqp_peer(law.spec, x, u_prev=u_prev)
        assert sol.u[0] == pytest.approx(U[0, 0], abs=tol("DAQP", "explicit_u_abs"))
        assert abs(sol.u[0] - u_prev[0]) <= 0.3 + 1e-9
