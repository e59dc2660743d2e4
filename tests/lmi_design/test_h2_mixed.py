"""h2syn (LMI, Riccati, python-control peer), state-feedback H∞, mixed H2/H∞ with LMI regions."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from lmi_design import InfeasibleLMI, RegionError, h2norm, hinfnorm
from lmi_design.h2 import h2syn
from lmi_design.regions import conic_sector, disk, half_plane
from lmi_design.state_feedback import hinfsyn_state_feedback, mixed_state_feedback
from tests.lmi_design.problems import random_plant, sgc_example7
from tests.solver_tolerances import tol

# Scherer, Gahinet & Chilali 1997, Example 7 (H2 channel): optimal H2 norm 7.74835, rtol 1e-4.
SGC7_H2 = 7.74835


def test_sgc_example7_h2_optimum_lmi_and_riccati() -> None:
    P = sgc_example7("h2")
    lmi = h2syn(P, 1, 1)
    ric = h2syn(P, 1, 1, method="riccati")
    assert ric.h2 == pytest.approx(SGC7_H2, rel=1e-4)
    assert lmi.h2_lmi == pytest.approx(SGC7_H2, rel=tol("CLARABEL", "h2_rel"))
    # Certificate: the returned controller stabilises and achieves its recomputed norm.
    for result in (lmi, ric):
        cl = P.lft(result.K)
        assert np.max(np.linalg.eigvals(cl.A).real) < 0
        assert h2norm(cl) == pytest.approx(result.h2, rel=1e-10)
    assert lmi.h2 >= ric.h2 * (1 - 1e-9)  # nobody beats the optimum
    assert lmi.h2 <= ric.h2 * (1 + 10 * tol("CLARABEL", "certificate_rel"))


def test_h2_riccati_matches_python_control_h2syn() -> None:
    pytest.importorskip("slycot", reason="SLICOT peer (python-control h2syn) not installed")
    P = random_plant(6, 2)
    ours = h2syn(P, 1, 1, method="riccati")
    peer = h2norm(P.lft(control.h2syn(P, 1, 1)))
    assert ours.h2 == pytest.approx(peer, rel=1e-8)
    assert h2syn(P, 1, 1).h2_lmi == pytest.approx(peer, rel=tol("CLARABEL", "h2_rel"))


def _lqr_plant(seed: int) -> tuple[control.StateSpace, np.ndarray]:
    """H2 state-feedback plant whose optimum is ``trace(B1ᵀ X B1)`` with X the LQR CARE."""
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.standard_normal((n, n))
    B1 = rng.standard_normal((n, 2))
    B2 = rng.standard_normal((n, 1))
    C1 = np.vstack([rng.standard_normal((2, n)), np.zeros((1, n))])
    D12 = np.array([[0.0], [0.0], [1.0]])
    X = scipy.linalg.solve_continuous_are(A, B2, C1.T @ C1, D12.T @ D12)
    P = control.ss(A, np.hstack([B1, B2]), C1, np.hstack([np.zeros((3, 2)), D12]))
    return P, np.sqrt(np.trace(B1.T @ X @ B1))


def test_h2_state_feedback_equals_lqr_optimum() -> None:
    P, optimum = _lqr_plant(1)
    result = mixed_state_feedback(1, h2_plant=P)
    assert result.h2 == pytest.approx(optimum, rel=tol("CLARABEL", "h2_rel"))
    assert result.h2 <= result.h2_bound * (1 + 1e-9)


def test_hinf_state_feedback_is_certified_and_beats_output_feedback() -> None:
    """Full-state information can only help: γ_sf ≤ γ_of for the SGC plant."""
    P = sgc_example7("hinf")
    Psf = control.ss(P.A, P.B, np.asarray(P.C)[:2], np.asarray(P.D)[:2])
    result = hinfsyn_state_feedback(Psf, 1)
    assert result.poles.real.max() < 0
    assert result.gamma <= result.gamma_lmi * (1 + tol("CLARABEL", "certificate_rel"))
    assert result.gamma_lmi <= 9.5081
    # The discrete bounded-real LMI: Tustin preserves the optimal level.
    discrete = hinfsyn_state_feedback(control.c2d(Psf, 0.05, "tustin"), 1)
    assert np.abs(discrete.poles).max() < 1
    assert discrete.gamma <= discrete.gamma_lmi * (1 + tol("CLARABEL", "certificate_rel"))


def test_mixed_design_meets_hinf_bound_and_every_region() -> None:
    P, optimum = _lqr_plant(1)
    regions = (half_plane(2.0), conic_sector(np.pi / 4), disk(-10.0, 30.0))
    # One common X for all constraints (SGC relaxation) is conservative: the bound is loose.
    result = mixed_state_feedback(1, h2_plant=P, hinf_plant=P, gamma=1e3, regions=regions)
    assert result.gamma <= 1e3
    for region in regions:
        assert all(region.contains(z) for z in result.poles), region.name
    assert result.poles.real.max() < -2.0
    assert np.all(np.abs(result.poles.imag) < -result.poles.real)
    # Constraints cost H2 performance; the bound is an upper bound of the true value.
    assert result.h2 >= optimum * (1 - 1e-6)
    assert result.h2 <= result.h2_bound * (1 + 1e-9)
    B = np.asarray(P.B)
    Acl = np.asarray(P.A) + B[:, 2:] @ result.K
    Ccl = np.asarray(P.C) + np.asarray(P.D)[:, 2:] @ result.K
    assert hinfnorm(control.ss(Acl, B[:, :2], Ccl, 0)).norm == pytest.approx(result.gamma, rel=1e-9)
    with pytest.raises(InfeasibleLMI):
        mixed_state_feedback(1, h2_plant=P, hinf_plant=P, gamma=1e-3)


def test_region_geometry_and_bad_parameters() -> None:
    assert half_plane(1.0).contains(-1.5) and not half_plane(1.0).contains(-0.5)
    assert disk(-2.0, 1.0).contains(-2.5 + 0.5j) and not disk(-2.0, 1.0).contains(-2.0 + 1.2j)
    sector = conic_sector(np.pi / 4)
    assert sector.contains(-1 + 0.9j) and not sector.contains(-1 + 1.1j)
    with pytest.raises(RegionError, match="radius"):
        disk(0.0, -1.0)
    with pytest.raises(RegionError, match="half_angle_rad"):
        conic_sector(2.0)
