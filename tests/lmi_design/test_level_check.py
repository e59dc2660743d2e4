"""The level an LMI solution proves (lmi_design.level_check): an upper bound, checked honestly.

References: Riccati optima from our Glover–Doyle bisection (which SLICOT SB10AD matches to
~1e-10 on these plants); SGC Example 7's published γ ≈ 9.5081 (Scherer, Gahinet & Chilali
1997).  A proven level below the optimum would be a false proof: every check here is that the
bound holds and is strict where it claims to be.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lmi_design import hinfsyn
from lmi_design.hinf_level import LevelProblem, level_shape
from lmi_design.hinf_lmi import null_space_bases, projected_lmis
from lmi_design.level_check import PROOF_RTOL, proven_level
from lmi_design.lmi_synthesis import hinfsyn_lmi
from lmi_design.partition import partition
from lmi_design.reference_plants import random_plant, sgc_example7, sp_example_2_11
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import solve


def _max_eig(b, X, Y, level):
    N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
    F_X, F_Y = projected_lmis(b.A, b.B1, b.C1, b.D11, N_X, N_Y, X, Y, level, discrete=False)
    return max(np.linalg.eigvalsh(F_X)[-1], np.linalg.eigvalsh(F_Y)[-1])


def _level_solution(P):
    b = partition(P, 1, 1)
    b = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    bs = scale_states(b, balancing_scaling(b))
    lp = LevelProblem(level_shape(bs, bounded=False))
    lp.assign(bs)
    assert solve(lp.problem).status.has_solution
    return bs, *lp.solution()


def test_proven_level_is_a_strict_solution_above_the_optimum() -> None:
    """SGC7: the proven level is ≥ the solver's and ≥ the Riccati optimum, the (scaled) X, Y
    satisfy both LMIs strictly there and not 1e-6 below it (when it had to be raised)."""
    P = sgc_example7("hinf")
    optimum = hinfsyn(P, 1, 1, method="riccati").gamma_lmi
    assert optimum == pytest.approx(9.5081, rel=1e-4)
    bs, level, X, Y = _level_solution(P)
    proven = proven_level(bs, level, X, Y)
    assert np.isfinite(proven)
    assert proven >= level
    assert proven >= optimum * (1 - 1e-9)
    assert proven / optimum - 1 < 1e-3  # a usable bound, not a vacuous one
    L = np.linalg.cholesky(X)
    c = max(1.0, (1 + 4 * PROOF_RTOL) / np.linalg.eigvalsh(L.T @ Y @ L)[0])
    assert _max_eig(bs, c * X, Y, proven) < 0
    if proven > level:
        assert _max_eig(bs, c * X, Y, proven * (1 - 1e-6)) >= 0


def test_a_non_solution_proves_nothing() -> None:
    """X = Y = I satisfies no H∞ LMI of SGC7 near its optimum; X not positive definite
    proves nothing either; a non-finite level is rejected."""
    b = partition(sgc_example7("hinf"), 1, 1)
    assert np.isinf(proven_level(b, 9.6, np.eye(3), np.eye(3)))
    assert np.isinf(proven_level(b, 1e3, -np.eye(3), np.eye(3)))
    assert np.isinf(proven_level(b, float("nan"), np.eye(3), np.eye(3)))


def test_synthesis_reports_a_proven_level_above_the_riccati_optimum() -> None:
    """Random order-6 plant: ``diagnostics.level_proven`` is an upper bound on the optimum
    (and finite here); the certified closed-loop level is one too."""
    P = random_plant(6, 600)
    optimum = hinfsyn(P, 1, 1, method="riccati").gamma_lmi
    res = hinfsyn_lmi(P, 1, 1, cache=None)
    proven = res.diagnostics.level_proven
    assert np.isfinite(proven)
    assert proven >= optimum * (1 - 1e-9)
    assert proven / optimum - 1 < 1e-3
    assert res.gamma >= optimum * (1 - 1e-9)
    assert np.isnan(hinfsyn(P, 1, 1, method="riccati").diagnostics.level_proven)


@pytest.mark.parametrize(
    "make", [lambda: random_plant(8, 801), lambda: sp_example_2_11()], ids=["rand8-801", "SP2.11"]
)
def test_recentred_level_is_proven_within_1e4_of_the_riccati_optimum(make):
    # Before the re-centred solve (slack congruence): 2.1e-4 and 3.5e-4 above the optimum.
    P = make()
    ref = hinfsyn(P, 1, 1, method="riccati").gamma_lmi
    res = hinfsyn_lmi(P, 1, 1)
    proven = res.diagnostics.level_proven
    assert ref * (1 - 1e-8) <= proven <= ref * (1 + 1e-4)
    assert res.diagnostics.solver_status == "optimal"
    assert res.gamma <= res.gamma_lmi * (1 + 1e-3)
