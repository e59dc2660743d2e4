"""The LMI path on the pendulum paper's own combined plant (issue 3), where Riccati applies.

``design_plant("combined", 0.03)`` (:mod:`frictionlab.reproductions.pendulum`): an integrator
at ``s = 0`` (cart position) and the weight pole at ``−0.03``, sampled at the rig's 2 ms
(poles at ``z = 1`` and ``0.99994``).  The reference values are the Riccati optima computed in
the same run (Glover–Doyle for H∞, the AREs/DAREs for H2); the LMI levels are compared with
the tolerance table's LMI-vs-Riccati tolerances and every controller is certified on the
plant recomputed here.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from lmi_design import (
    InfeasibleLMI,
    LmiDesignError,
    SolverFailed,
    SynthesisStatus,
    h2norm,
    h2syn,
    hinfsyn,
)
from lmi_design import lmi_synthesis as syn
from lmi_design.level_check import proven_level
from lmi_design.partition import partition
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import SolveStatus
from tests.lmi_design.peer_norms import assert_hinf_certified, assert_proven_level_near
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")
GAMMA_VS_RICCATI = tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
H2_REL = tol("CLARABEL", "h2_rel")
RIG_SAMPLE_TIME_S = 0.002


@pytest.fixture(scope="module")
def combined() -> tuple[control.StateSpace, int, int]:
    pendulum = pytest.importorskip("frictionlab.reproductions.pendulum")
    from plants import CartPendulum

    gp = pendulum.design_plant("combined", 0.03, rig=CartPendulum())
    return gp.P, gp.nmeas, gp.ncon


def test_continuous_h2_lmi_matches_the_riccati_optimum(combined) -> None:
    """Its one strict optimal-trace solve ends in solver_error; the rescaled re-solve converges
    (measured: certified 5.7e-5 above the ARE optimum 1.52013)."""
    P, nmeas, ncon = combined
    ric = h2syn(P, nmeas, ncon, method="riccati")
    lmi = h2syn(P, nmeas, ncon)
    cl = P.lft(lmi.K)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    norm = h2norm(cl)
    assert norm == pytest.approx(lmi.h2, rel=1e-8)
    assert norm >= ric.h2 * (1 - 1e-9)  # the ARE controller is optimal: nothing beats it
    assert norm <= ric.h2 * (1 + H2_REL)
    assert lmi.status is SynthesisStatus.OPTIMAL


def test_discrete_hinf_lmi_at_the_rig_rate_matches_the_riccati_optimum(combined) -> None:
    """At 2 ms the discrete level LMIs fail in Clarabel (solver_error at every bound); the
    design runs on the bilinear image and is certified on the discrete plant (measured: proven
    2.6e-6 above the Riccati optimum 0.978727, certified 2.9e-4 above)."""
    P, nmeas, ncon = combined
    Pd = control.c2d(P, RIG_SAMPLE_TIME_S)
    ric = hinfsyn(Pd, nmeas, ncon, method="riccati")
    lmi = hinfsyn(Pd, nmeas, ncon)
    assert lmi.K.dt == pytest.approx(RIG_SAMPLE_TIME_S)
    assert lmi.diagnostics.via_bilinear
    assert lmi.status is SynthesisStatus.OPTIMAL
    cl = Pd.lft(lmi.K)
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
    level = lmi.gamma_lmi * (1 + lmi.diagnostics.backoff)
    assert_hinf_certified(cl, lmi.gamma, level, CERT)
    assert_proven_level_near(lmi, ric.gamma_lmi, GAMMA_VS_RICCATI)


def test_discrete_h2_lmi_at_the_rig_rate_is_refused_not_misreported(combined) -> None:
    """Known limit: the discrete H2 LMIs at 2 ms do not solve (solver_error, or an
    OPTIMAL_INACCURATE trace far from the DARE optimum 0.0680).  The synthesis must then refuse
    (a package error), never return a controller whose level is not what it says."""
    P, nmeas, ncon = combined
    Pd = control.c2d(P, RIG_SAMPLE_TIME_S)
    ric = h2syn(Pd, nmeas, ncon, method="riccati")
    try:
        lmi = h2syn(Pd, nmeas, ncon)
    except LmiDesignError as exc:
        assert not isinstance(exc, InfeasibleLMI)  # nothing about feasibility was proven
        return
    norm = h2norm(Pd.lft(lmi.K))
    assert norm == pytest.approx(lmi.h2, rel=1e-8)
    assert norm >= ric.h2 * (1 - 1e-9)
    if lmi.status is SynthesisStatus.OPTIMAL:
        assert norm <= ric.h2 * (1 + H2_REL)


def test_public_optimal_level_proves_what_it_reports(combined) -> None:
    """optimal_level: its proven level within the LMI-vs-Riccati tolerance of the Riccati
    optimum, and its X, Y (returned in the plant's own coordinates) mapped back to the balanced
    ones the proof ran in prove that level again (re-checked here).  Checked there: in the
    unbalanced coordinates the same X, Y prove only 0.97986 (2e-3 more), the eigenvalue test
    being relative to ``‖F‖``."""
    P, nmeas, ncon = combined
    b = partition(P, nmeas, ncon)
    found = syn.optimal_level(b)
    level, status, proven, X, Y = found
    assert status.has_solution
    assert X.shape == Y.shape == (P.nstates, P.nstates)
    ric = hinfsyn(P, nmeas, ncon, method="riccati").gamma_lmi
    assert level <= proven <= ric * (1 + GAMMA_VS_RICCATI)
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    t = balancing_scaling(b0)
    Xs = X / t[:, None] / t[None, :]
    Ys = t[:, None] * Y * t[None, :]
    rechecked = proven_level(scale_states(b0, t), level, Xs, Ys)
    assert rechecked == pytest.approx(proven, rel=1e-6)


def test_a_solver_failure_is_not_reported_as_infeasibility(combined, monkeypatch) -> None:
    """Every level solve failing in the backend raises SolverFailed (an LmiDesignError, not an
    InfeasibleLMI) with the status and a hint; a continuous plant has no bilinear fallback."""
    P, nmeas, ncon = combined

    def failing(*_args, **_kwargs):
        return np.inf, SolveStatus.SOLVER_ERROR, np.empty((0, 0)), np.empty((0, 0))

    monkeypatch.setattr(syn, "_level_solve", failing)
    with pytest.raises(SolverFailed) as info:
        hinfsyn(P, nmeas, ncon)
    assert not isinstance(info.value, InfeasibleLMI)
    assert info.value.solver_status == "solver_error" and not info.value.proven_infeasible
    assert "method='riccati'" in str(info.value)


@pytest.mark.parametrize("backoff", [2.0, 0.5, 0.0, -1e-3, float("nan")])
def test_backoff_outside_its_range_is_refused(combined, backoff: float) -> None:
    """backoff=2 used to return γ = 1.53 labelled OPTIMAL (optimum 0.978)."""
    P, nmeas, ncon = combined
    with pytest.raises(ValueError, match="backoff"):
        hinfsyn(P, nmeas, ncon, backoff=backoff)


def test_failed_rebuild_rungs_are_all_tried_quietly(monkeypatch, caplog) -> None:
    """Requested level on a singular plant (integrator zero at s = 0): when the rebuild rungs
    fail in the solver, every rung of the ladder is still tried (a smaller back-off can solve
    where the full-slack rung failed: the pendulum tracking design), and nothing is logged as a
    warning."""
    import logging

    P = control.ss(
        [[0.0]], [[1.0, 0.0, 1.0]], [[0.0], [0.0], [1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    )  # fmt: skip
    real_solve = syn.solve
    rebuild_solves: list[float] = []

    def failing_rebuild(problem, solver, **kwargs):  # type: ignore[no-untyped-def]
        if "canon_backend" in kwargs:  # the level problems: solved for real
            return real_solve(problem, solver, **kwargs)
        rebuild_solves.append(1.0)
        report = real_solve(problem, solver, **kwargs)
        return dataclasses.replace(
            report, status=SolveStatus.SOLVER_ERROR, raw_status="solver_error"
        )

    monkeypatch.setattr(syn, "solve", failing_rebuild)
    with caplog.at_level(logging.WARNING, logger="lmi_design"):
        with pytest.raises(LmiDesignError):
            hinfsyn(P, 1, 1, gamma=2.0)
    assert len(rebuild_solves) > len(syn._BOUND_FACTORS)  # more than one rung per bound
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
