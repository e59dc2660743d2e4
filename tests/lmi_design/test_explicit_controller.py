"""Closed-form H∞ controller from X, Y of the projected LMIs (lmi_design.explicit_controller).

The answer is checked twice, independently of the formulas: the full linearised closed-loop
LMI (:func:`lmi_design.reconstruct.hinf_matrix`, Scherer, Gahinet & Chilali 1997, §IV) at
the completed ``(Â, B̂, Ĉ, D̂)`` must be negative definite, and the closed loop of the
controller must be stable with ``‖T‖∞ ≤ γ`` (Hamiltonian bisection, certify_hinf).  The levels
come from the Riccati optimum (lmi_design.riccati.optimal_level) backed off by 1%.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from lmi_design import _algebra as alg
from lmi_design.certify import certify_hinf
from lmi_design.explicit_controller import (
    ExplicitControllerError,
    explicit_controller,
    explicit_variables,
)
from lmi_design.hinf_level import level_shape
from lmi_design.level_margin import LevelMarginProblem
from lmi_design.lmi_synthesis import hinfsyn_lmi
from lmi_design.partition import partition
from lmi_design.reconstruct import hinf_matrix
from lmi_design.riccati import optimal_level
from lmi_design.scaling import balancing_scaling, scale_performance, scale_states
from lmi_design.solvers import solve
from tests.lmi_design.peer_norms import assert_hinf_certified
from tests.lmi_design.problems import random_plant, sgc_example7, sp_example_2_11
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")

PLANTS = {
    "SGC7": lambda: sgc_example7("hinf"),
    "SP2.11": sp_example_2_11,
    "rand6": lambda: random_plant(6, 601),
    "SGC7-zoh": lambda: control.c2d(sgc_example7("hinf"), 0.05, "zoh"),
}

# Bound on X, Y of the margin solve (balanced, performance-scaled plant).  S&P 2.11 needs
# 3e4 (infeasible at 1e4: its X, Y span ~4 decades); with a bound far above what is needed
# the margin solve drives X, Y to it and the linearised LMI's slack (~1e-6) sinks below the
# rounding of its ~1e5-sized entries (S&P at 1e5: λ_max +1.2e-4, although the controller
# still certifies) — the synthesis sets the bound from the level solution instead.
BOUNDS = {"SP2.11": 3e4}


def _margin_xy(b, gamma, bound):
    mp = LevelMarginProblem(level_shape(b, bounded=True))
    mp.assign(b, gamma=gamma, bound=bound)
    report = solve(mp.problem, "CLARABEL", quiet=True)
    assert report.status.has_solution, report.raw_status
    t, X, Y = mp.solution()
    assert t > 0
    return X, Y


@pytest.mark.parametrize("name", list(PLANTS))
def test_explicit_controller_certifies(name):
    P = PLANTS[name]()
    b0 = partition(P, 1, 1)
    b = dataclasses.replace(b0, D22=np.zeros_like(b0.D22))
    # The synthesis's diagonal state balancing (S&P 2.11's raw X, Y need more than 1e6).
    # and its performance scaling (z / γ_opt: optimum 1), as hinfsyn_lmi rebuilds.
    t = balancing_scaling(b)
    level = optimal_level(b)
    b = scale_performance(scale_states(b, t), level)
    gamma = 1.01
    X, Y = _margin_xy(b, gamma, BOUNDS.get(name, 1e3))
    values = explicit_variables(b, X, Y, gamma)
    M = hinf_matrix(b, values, gamma)
    # The linearised closed-loop LMI holds strictly: its largest eigenvalue is negative by far
    # more than the rounding of its entries (~1e-16·‖M‖ per entry; the margin solve imposes
    # a strictness of 1e-6 on the projected LMIs, which the completion keeps).
    assert np.linalg.eigvalsh(M)[-1] < -1e-12 * np.linalg.norm(M, 2)
    cm = explicit_controller(b, X, Y, gamma)
    # A state scaling of the plant leaves its u → y map, hence K, unchanged; D22 by loop shift.
    K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b0.D22)
    cert = certify_hinf(P, K, gamma * level)
    assert cert.passed, (cert.stable, cert.norm / gamma)


@pytest.mark.parametrize("name", ["SGC7", "SP2.11", "SGC7-zoh"])
def test_synthesis_with_explicit_rebuild(name):
    P = PLANTS[name]()
    r = hinfsyn_lmi(P, 1, 1, explicit=True)
    assert r.diagnostics.rebuild == "explicit"
    assert_hinf_certified(r.closed_loop, r.gamma, r.gamma_lmi, CERT)
    # The level and its back-off are those of the LMI rebuild: the same δ ladder.
    assert r.gamma <= r.gamma_lmi * (1 + r.diagnostics.backoff) * (1 + CERT)


def test_coupling_not_positive_definite_is_an_error():
    b = partition(sgc_example7("hinf"), 1, 1)
    X = Y = 0.5 * np.eye(b.n)  # [[X, I], [I, Y]] has eigenvalue −0.5
    with pytest.raises(ExplicitControllerError, match=r"coupling.*smallest eigenvalue is -5"):
        explicit_controller(b, X, Y, 10.0)


def test_level_below_feedthrough_is_an_error():
    b = partition(sp_example_2_11(), 1, 1)
    X = Y = 2.0 * np.eye(b.n)
    norm_D11 = np.linalg.norm(b.D11, 2)
    with pytest.raises(ExplicitControllerError, match="gamma: expected above"):
        explicit_controller(b, X, Y, 0.5 * norm_D11 if norm_D11 > 0 else 1e-300)


def test_requested_level_keeps_the_lmi_rebuild():
    # A suboptimal design uses the LMI rebuild (its controller poles stay slower; see
    # lmi_synthesis.EXPLICIT_REBUILD), and still meets the requested level.
    P = sgc_example7("hinf")
    r = hinfsyn_lmi(P, 1, 1, gamma=10.0, explicit=True)
    assert r.diagnostics.rebuild == "lmi"
    assert_hinf_certified(r.closed_loop, r.gamma, 10.0, CERT)
