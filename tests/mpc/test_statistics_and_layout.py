"""Statistics summaries (known values) and the QP layout / Hessian pattern bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from mpc import CommandSource, MPCSpec, SolveStatus
from mpc.osqp_ import map_status
from mpc.qp_builder import build_qp, hessian_data
from mpc.statistics import GROWTH_RECORDS, StatisticsRecorder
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


@pytest.mark.parametrize("capacity", [16, 1000, 5000])
def test_growth_in_blocks_keeps_every_record_and_the_summary(capacity: int) -> None:
    """Past its capacity the recorder adds blocks; the summary is numpy's on all records."""
    rng = np.random.default_rng(11)
    n = 16 + 2 * GROWTH_RECORDS + 5  # crosses two block boundaries when capacity is 16
    step = rng.lognormal(-11, 0.5, n)
    solver = step * rng.uniform(0.2, 0.8, n)
    iters = rng.integers(0, 60, n)
    fallback = {3, 1040, n - 1}
    rec = StatisticsRecorder(capacity=capacity)
    for i in range(n):
        source = CommandSource.LQR if i in fallback else CommandSource.QP
        status = SolveStatus.MAX_ITER if i in fallback else SolveStatus.OPTIMAL
        rec.record(step[i], solver[i], int(iters[i]), status, source)
    assert len(rec) == n
    expected_capacity = capacity + GROWTH_RECORDS * max(0, -(-(n - capacity) // GROWTH_RECORDS))
    assert rec.capacity == expected_capacity
    np.testing.assert_array_equal(rec.step_times_s(), step)
    np.testing.assert_array_equal(rec.iterations(), iters.astype(float))
    s = rec.summary()
    assert s.n_steps == n
    assert s.step_median_s == float(np.median(step))
    assert s.step_p99_s == float(np.percentile(step, 99))
    assert s.step_max_s == float(step.max())
    assert s.solver_p99_s == float(np.percentile(solver, 99))
    assert s.iterations_max == float(iters.max())
    assert [e.step_index for e in s.events] == sorted(fallback)
    assert s.source_counts == {"qp": n - 3, "lqr": 3}
    rec.reset()
    assert len(rec) == 0 and rec.capacity == max(16, capacity)


def test_capacity_must_be_an_int() -> None:
    with pytest.raises(TypeError, match="capacity"):
        StatisticsRecorder(capacity=1e4)  # type: ignore[arg-type]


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
