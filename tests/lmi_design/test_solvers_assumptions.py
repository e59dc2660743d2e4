"""Solver status table, solver availability, and the Riccati assumption checks."""

from __future__ import annotations

import logging
import subprocess
import sys

import control
import cvxpy as cp
import numpy as np
import pytest

from lmi_design import SolverUnavailable, SolveStatus, hinfsyn, partition
from lmi_design.assumptions import riccati_violations
from lmi_design.solvers import STATUS_TABLE, is_available, resolve_solver, solve
from tests.lmi_design.problems import compleib_plant, sgc_example7


def test_every_cvxpy_status_is_mapped_once() -> None:
    for status in (
        cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE,
        cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE, cp.SOLVER_ERROR, cp.USER_LIMIT,
    ):  # fmt: skip
        assert status in STATUS_TABLE
    assert STATUS_TABLE[cp.OPTIMAL_INACCURATE] is SolveStatus.OPTIMAL_INACCURATE
    assert STATUS_TABLE[cp.OPTIMAL_INACCURATE].has_solution
    assert not STATUS_TABLE[cp.INFEASIBLE_INACCURATE].has_solution


class _InaccurateProblem:
    """Stands in for a cvxpy problem whose backend ends "almost solved"."""

    status = cp.OPTIMAL_INACCURATE
    solver_stats = None
    compilation_time = 0.0

    def solve(self, **_: object) -> None:
        return None


def test_inaccurate_is_surfaced_with_a_warning(caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="lmi_design.solvers"):
        report = solve(_InaccurateProblem(), "CLARABEL")  # type: ignore[arg-type]
    assert report.status is SolveStatus.OPTIMAL_INACCURATE
    assert "OPTIMAL_INACCURATE" in caplog.text


def test_iteration_limit_is_its_own_status() -> None:
    x = cp.Variable()
    problem = cp.Problem(cp.Minimize(x), [cp.norm(cp.hstack([x, 1.0])) <= x + 1.0])
    assert solve(problem, "CLARABEL", max_iter=1).status is SolveStatus.ITERATION_LIMIT


def test_solver_names_and_availability() -> None:
    with pytest.raises(ValueError, match="solver"):
        resolve_solver("GUROBI")
    if not is_available("MOSEK"):
        with pytest.raises(SolverUnavailable, match="pip install mosek"):
            hinfsyn(sgc_example7("hinf"), 1, 1, solver="MOSEK")
    code = (
        "import sys, lmi_design.solvers as s\n"
        "before = set(sys.modules)\n"
        "[s.is_available(n) for n in ('CLARABEL', 'SCS', 'MOSEK')]\n"
        "print(sorted(set(sys.modules) - before))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", "availability must be checked without importing"


def test_imaginary_axis_zero_is_detected_and_lmi_still_designs() -> None:
    """``ẋ = w₁ + u``, ``z = (0·x, u)``: the integrator is a zero of (A, B2, C1, D12) at s = 0."""
    P = control.ss(
        [[0.0]], [[1.0, 0.0, 1.0]], [[0.0], [0.0], [1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    )  # fmt: skip
    assert riccati_violations(partition(P, 1, 1)) == ["no imaginary-axis zeros of (A, B2, C1, D12)"]
    result = hinfsyn(P, 1, 1)
    assert result.status.value == "suboptimal_singular"
    cl = P.lft(result.K)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0


def test_rank_deficient_d12_is_reported(compleib) -> None:
    """COMPleib NN3 has D12 = 0 and D21 = 0."""
    P, nmeas, ncon = compleib_plant(compleib["NN3"])
    violations = riccati_violations(partition(P, nmeas, ncon))
    assert violations[0].startswith("D12 full column rank (rank 0")
    assert violations[1].startswith("D21 full row rank (rank 0")
    assert riccati_violations(partition(sgc_example7("hinf"), 1, 1)) == []


@pytest.mark.parametrize(
    ("status", "solver", "proven"),
    [
        ("infeasible", "CLARABEL", True),
        ("infeasible_inaccurate", "SCS", True),
        ("γ-test failed", "riccati", True),
        ("solver_error", "CLARABEL", False),
        ("optimal_inaccurate", "CLARABEL", False),
    ],
)
def test_infeasible_lmi_says_whether_infeasibility_is_proven(
    status: str, solver: str, proven: bool
) -> None:
    """A backend failure is not an infeasibility certificate: the error says which it is."""
    from lmi_design import InfeasibleLMI

    err = InfeasibleLMI(2.5, status, solver)
    assert err.proven_infeasible is proven
    assert str(err).startswith("LMIs infeasible" if proven else "no solution found")
    assert repr(status) in str(err) and "gamma = 2.5" in str(err)


class _WarningProblem:
    """A stand-in for a cvxpy problem whose solve warns as cvxpy does on an inaccurate solve
    (the same message, attributed to ``cvxpy.problems.problem``)."""

    status = cp.OPTIMAL_INACCURATE
    solver_stats = None
    compilation_time = 0.0

    def solve(self, **_: object) -> None:
        import warnings

        warnings.warn_explicit(
            "Solution may be inaccurate. Try another solver, adjusting the solver settings, "
            "or solve with verbose=True for more information.",
            UserWarning,
            "problem.py",
            1446,
            module="cvxpy.problems.problem",
        )


def test_inaccurate_warning_is_filtered_under_threads() -> None:
    """cvxpy's duplicate UserWarning stays out from solves in two threads at once, the status
    is still mapped, and solve leaves the process-wide filter list as it found it (the old
    per-solve ``catch_warnings`` swapped that list and was not thread-safe)."""
    import threading
    import warnings

    statuses: list[SolveStatus] = []
    with warnings.catch_warnings(record=True) as caught:
        solve(_WarningProblem(), "CLARABEL", quiet=True)  # type: ignore[arg-type]
        before = list(warnings.filters)
        barrier = threading.Barrier(2)

        def run() -> None:
            barrier.wait()
            for _ in range(200):
                statuses.append(solve(_WarningProblem(), "CLARABEL", quiet=True).status)  # type: ignore[arg-type]

        threads = [threading.Thread(target=run) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        after = list(warnings.filters)
        warnings.warn_explicit(
            "another cvxpy warning", UserWarning, "problem.py", 1, module="cvxpy.x"
        )
    assert statuses == [SolveStatus.OPTIMAL_INACCURATE] * 400
    assert after == before
    messages = [str(w.message) for w in caught]
    assert not [m for m in messages if m.startswith("Solution may be inaccurate")]
    assert "another cvxpy warning" in messages  # the capture itself works
