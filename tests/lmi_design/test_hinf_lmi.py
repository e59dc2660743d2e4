"""The projected H∞ LMI builder: known optimum, DPP re-solves, certificates in numpy."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from lmi_design.errors import PartitionError
from lmi_design.hinf_lmi import build_hinf_feasibility
from lmi_design.partition import partition
from lmi_design.solvers import SolveStatus, solve
from tests.lmi_design.problems import sgc_example7
from tests.solver_tolerances import tol

# Scherer, Gahinet & Chilali 1997, Example 7 (H∞ channel): optimal γ ≈ 9.508 (reference README);
# SLICOT SB10AD on the same plant reports 9.50809, the LMI optimum is 9.50814.
SGC7_GAMMA = 9.5081


def _blocks():
    return partition(sgc_example7("hinf"), nmeas=1, ncon=1)


def _gahinet_apkarian_eigs(b, X, Y, gamma):
    """Extreme eigenvalues of the continuous projected LMIs (written out independently),
    relative to each matrix's norm."""
    n = b.n
    N_X = np.linalg.svd(np.hstack([b.B2.T, b.D12.T]))[2][b.m2 :].T
    N_Y = np.linalg.svd(np.hstack([b.C2, b.D21]))[2][b.p2 :].T
    M_X = np.block(
        [
            [b.A @ X + X @ b.A.T, X @ b.C1.T, b.B1],
            [b.C1 @ X, -gamma * np.eye(b.p1), b.D11],
            [b.B1.T, b.D11.T, -gamma * np.eye(b.m1)],
        ]
    )
    M_Y = np.block(
        [
            [b.A.T @ Y + Y @ b.A, Y @ b.B1, b.C1.T],
            [b.B1.T @ Y, -gamma * np.eye(b.m1), b.D11.T],
            [b.C1, b.D11, -gamma * np.eye(b.p1)],
        ]
    )
    T_X = np.block(
        [[N_X, np.zeros((n + b.p1, b.m1))], [np.zeros((b.m1, N_X.shape[1])), np.eye(b.m1)]]
    )
    T_Y = np.block(
        [[N_Y, np.zeros((n + b.m1, b.p1))], [np.zeros((b.p1, N_Y.shape[1])), np.eye(b.p1)]]
    )
    coupling = np.block([[X, np.eye(n)], [np.eye(n), Y]])
    F_X, F_Y = T_X.T @ M_X @ T_X, T_Y.T @ M_Y @ T_Y
    return (
        np.linalg.eigvalsh(F_X).max() / max(1.0, np.linalg.norm(F_X, 2)),
        np.linalg.eigvalsh(F_Y).max() / max(1.0, np.linalg.norm(F_Y, 2)),
        np.linalg.eigvalsh(coupling).min() / max(1.0, np.linalg.norm(coupling, 2)),
    )


def test_optimal_level_of_sgc_example7_and_certificate() -> None:
    b = _blocks()
    lmi = build_hinf_feasibility(
        b.A, b.B1, b.B2, b.C1, b.C2, b.D11, b.D12, b.D21, gamma=None, bound=1e4
    )
    report = solve(lmi.problem, "CLARABEL")
    assert report.status is SolveStatus.OPTIMAL
    assert lmi.gamma_value == pytest.approx(SGC7_GAMMA, rel=tol("CLARABEL", "gamma_rel"))
    eig_x, eig_y, eig_c = _gahinet_apkarian_eigs(b, lmi.X.value, lmi.Y.value, lmi.gamma_value)
    # Interior-point residuals scale with the size of X, Y: the check is relative.
    slack = tol("CLARABEL", "lmi_eig_rel")
    assert eig_x <= slack and eig_y <= slack
    assert eig_c >= -slack


def test_dpp_resolve_matches_fresh_builds() -> None:
    """A bisection parameter entering C1 only re-solves, and gives the fresh-build answer."""
    b = _blocks()
    k = cp.Parameter(nonneg=True)
    lmi = build_hinf_feasibility(
        b.A, b.B1, b.B2, k * b.C1, b.C2, b.D11, b.D12, b.D21, gamma=None, bound=1e4
    )
    assert lmi.problem.is_dpp()
    for value in (0.5, 2.0):
        k.value = value
        solve(lmi.problem)
        fresh = build_hinf_feasibility(
            b.A, b.B1, b.B2, value * b.C1, b.C2, b.D11, b.D12, b.D21, gamma=None, bound=1e4
        )
        solve(fresh.problem)
        assert lmi.gamma_value == pytest.approx(fresh.gamma_value, rel=tol("CLARABEL", "gamma_rel"))


def test_fixed_level_feasibility_brackets_the_optimum() -> None:
    b = _blocks()
    g = cp.Parameter(pos=True)
    lmi = build_hinf_feasibility(
        b.A, b.B1, b.B2, b.C1, b.C2, b.D11, b.D12, b.D21, gamma=g, bound=1e4
    )
    g.value = SGC7_GAMMA * 1.01
    assert solve(lmi.problem).status is SolveStatus.OPTIMAL
    g.value = SGC7_GAMMA * 0.99
    assert solve(lmi.problem).status is SolveStatus.INFEASIBLE


def test_discrete_level_equals_continuous_one_under_the_bilinear_map() -> None:
    """Tustin maps the imaginary axis onto the unit circle and proper controllers one-to-one,
    so the optimal discrete level of ``c2d(P, dt, "tustin")`` is the continuous optimum."""
    import control

    bd = partition(control.c2d(sgc_example7("hinf"), 0.05, "tustin"), nmeas=1, ncon=1)
    lmi = build_hinf_feasibility(
        bd.A,
        bd.B1,
        bd.B2,
        bd.C1,
        bd.C2,
        bd.D11,
        bd.D12,
        bd.D21,
        gamma=None,
        discrete=True,
        bound=1e4,
    )
    assert solve(lmi.problem).status.has_solution
    assert lmi.gamma_value == pytest.approx(SGC7_GAMMA, rel=tol("CLARABEL", "gamma_rel"))


def test_numeric_blocks_are_required_for_the_null_spaces() -> None:
    b = _blocks()
    k = cp.Parameter()
    with pytest.raises(PartitionError, match="B2"):
        build_hinf_feasibility(b.A, b.B1, k * b.B2, b.C1, b.C2, b.D11, b.D12, b.D21)
    with pytest.raises(PartitionError, match="C1"):
        build_hinf_feasibility(b.A, b.B1, b.B2, b.C1[:, :2], b.C2, b.D11, b.D12, b.D21)
