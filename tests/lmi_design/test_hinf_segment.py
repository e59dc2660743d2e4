"""The segment between the stopped centring iterate and the re-centred optimum (lmi_design.lmi_synthesis).

Skogestad & Postlethwaite Example 2.11 is the plant whose first level solve stops at the
iteration cap.  The projected LMIs and the coupling are affine in ``(X, Y, γ)``, so the point of
the segment at a level between the two proven levels must satisfy them there: checked here in
double precision with the Gahinet–Apkarian matrices of :func:`lmi_design.hinf_lmi.projected_lmis`
(not the cvxpy problem), and the design that uses it must certify on the closed loop
(Hamiltonian bisection against SLICOT's norm, ``peer_norms``) at the optimum of the Riccati
reference (Skogestad & Postlethwaite: γ ≈ 1.37).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lmi_design import hinfsyn
from lmi_design import lmi_synthesis as ls
from lmi_design.hinf_lmi import null_space_bases, projected_lmis
from lmi_design.partition import partition
from lmi_design.scaling import balancing_scaling, scale_states
from tests.lmi_design.peer_norms import assert_hinf_certified, assert_proven_level_near
from tests.lmi_design.problems import sp_example_2_11
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")
LMI_VS_RICCATI = tol("CLARABEL", "gamma_lmi_vs_riccati_rel")


def _balanced_sp():
    b = partition(sp_example_2_11(), 1, 1)
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    return scale_states(b0, balancing_scaling(b0))


def test_segment_point_is_strictly_feasible_at_the_interpolated_level() -> None:
    bs = _balanced_sp()
    found = ls._optimal_level(bs, "CLARABEL", ls._Clock(), None, refine=True)
    seg = found.segment
    assert seg is not None  # S&P 2.11's centring solve stops at CENTRING_MAX_ITER
    assert seg.level_optimum < seg.level_interior
    N_X, N_Y = null_space_bases(bs.B2, bs.C2, bs.D12, bs.D21)
    for delta in (3e-4, 6e-4):
        point = ls._segment_point(found, delta, np.inf, lambda X, Y: (X, Y))
        assert point is not None
        X, Y = point
        level = found.level * (1 + delta)
        F_X, F_Y = projected_lmis(bs.A, bs.B1, bs.C1, bs.D11, N_X, N_Y, X, Y, level, discrete=False)
        for F in (F_X, F_Y):
            w = np.linalg.eigvalsh(F)
            assert w[-1] < -1e-12 * np.abs(w).max()
        n = bs.n
        coupling = np.block([[X, np.eye(n)], [np.eye(n), Y]])
        assert np.linalg.eigvalsh(coupling)[0] > 0


def test_segment_point_outside_the_segment_or_bound_is_refused() -> None:
    bs = _balanced_sp()
    found = ls._optimal_level(bs, "CLARABEL", ls._Clock(), None, refine=True)
    same = lambda X, Y: (X, Y)  # noqa: E731
    assert ls._segment_point(found, -1e-3, np.inf, same) is None  # below the optimum
    assert ls._segment_point(found, 3e-4, 1e-3, same) is None  # X, Y above the bound
    no_segment = dataclasses.replace(found, segment=None)
    assert ls._segment_point(no_segment, 3e-4, np.inf, same) is None


def test_design_through_the_segment_certifies_at_the_riccati_optimum() -> None:
    P = sp_example_2_11()
    r = ls.hinfsyn_lmi(P, 1, 1, cache=None)
    assert r.diagnostics.rebuild == "explicit"
    # The controller came from the segment (two level solves, no margin problem checked out):
    # otherwise this test would certify the margin-solve path instead.
    assert r.diagnostics.problems_compiled == 2
    assert_hinf_certified(r.closed_loop, r.gamma, r.gamma_lmi, CERT)
    assert r.gamma <= r.gamma_lmi * (1 + r.diagnostics.backoff) * (1 + CERT)
    assert_proven_level_near(r, hinfsyn(P, 1, 1, method="riccati").gamma_lmi, LMI_VS_RICCATI)
