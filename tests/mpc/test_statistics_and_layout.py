"""Statistics summaries (known values) and the QP layout / Hessian pattern bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from mpc import CommandSource, MPCSpec, SolveStatus
from mpc.osqp_ import map_status
from mpc.qp_builder import build_qp, hessian_data
from mpc.statistics import StatisticsRecorder
from tests.mpc.models import cart_pendulum


def test_summary_percentiles_counts_and_events() -> None:
    rec = StatisticsRecorder(capacity=16)  # grows past 16 records
    times = np.arange(1, 101) * 1e-6  # 1..100 µs
    for i, t in enumerate(times):
        status = SolveStatus.OPTIMAL_INACCURATE if i % 10 == 0 else SolveStatus.OPTIMAL
        source = CommandSource.SHIFTED_PLAN if i == 50 else CommandSource.QP
        rec.record(t, t / 2, i % 7, status, source)
    s = rec.summary()
    assert s.n_steps == 100
    assert s.step_median_s == pytest.approx(50.5e-6)
    assert s.step_p99_s == pytest.approx(np.percentile(times, 99))
    assert s.step_max_s == pytest.approx(100e-6)
    assert s.solver_median_s == pytest.approx(25.25e-6)
    assert s.status_counts == {"optimal": 90, "optimal_inaccurate": 10}
    assert s.n_inaccurate == 9  # inaccurate solutions used; step 50 (inaccurate) fell back
    assert s.source_counts == {"qp": 99, "shifted_plan": 1}
    assert [e.step_index for e in s.events] == [50]
    rec.reset()
    assert rec.summary().n_steps == 0


def test_status_table_covers_every_osqp_status() -> None:
    import osqp

    mapped = {map_status(int(v)) for v in osqp.SolverStatus}
    assert SolveStatus.OPTIMAL in mapped and SolveStatus.OPTIMAL_INACCURATE in mapped
    assert map_status(int(osqp.SolverStatus.OSQP_MAX_ITER_REACHED)) is SolveStatus.MAX_ITER
    assert map_status(int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE)) is SolveStatus.INFEASIBLE
    assert map_status(-12345) is SolveStatus.ERROR


def test_hessian_data_matches_pattern_and_cost_definition() -> None:
    spec = MPCSpec.from_model(
        cart_pendulum(),
        4,
        np.diag([1.0, 2.0, 3.0, 4.0]),
        0.5,
        x_min=[-1, -np.inf, -1, -np.inf],
        x_max=[1, np.inf, 1, np.inf],
        soft_quadratic=0.25,
    )
    qp = build_qp(spec)
    lay = qp.layout
    assert sp.triu(qp.P).nnz == qp.P.nnz  # upper triangular
    np.testing.assert_array_equal(qp.P.data, hessian_data(spec, lay))
    P = (qp.P + sp.triu(qp.P, 1).T).toarray()
    np.testing.assert_allclose(P[lay.x(2), lay.x(2)], 2 * spec.Q)
    np.testing.assert_allclose(P[lay.x(4), lay.x(4)], 2 * spec.P_N)
    np.testing.assert_allclose(P[lay.u(3), lay.u(3)], [[1.0]])
    np.testing.assert_allclose(np.diag(P[lay.s(1), lay.s(1)]), [0.5, 0.5])
    assert lay.n_variables == 5 * 4 + 4 + 4 * 2
    assert qp.A.shape == (lay.n_constraints, lay.n_variables)
