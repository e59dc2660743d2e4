"""hinfsyn: published optima, LMI vs Riccati (ours and SLICOT), certificates, bad input."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from lmi_design import (
    AssumptionViolation,
    InfeasibleLMI,
    NonFiniteData,
    NotStabilizable,
    PartitionError,
    RiccatiInfeasible,
    SynthesisStatus,
    hinfnorm,
    hinfsyn,
    partition,
)
from lmi_design.hinf_lmi import null_space_bases, projected_lmis
from tests.lmi_design.peer_norms import assert_hinf_certified, assert_proven_level_near
from tests.lmi_design.problems import compleib_plant, random_plant, sgc_example7, sp_example_2_11
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")
# The level the LMI solution proves vs the Riccati optimum (see the table for the measurements).
LMI_VS_RICCATI = tol("CLARABEL", "gamma_lmi_vs_riccati_rel")


def assert_certified(P: control.StateSpace, result) -> None:
    """Independent closed-loop check (SLICOT + sweep, not ``hinfnorm``): stable, ≤ target."""
    target = result.gamma_lmi * (1 + result.diagnostics.backoff)
    assert_hinf_certified(P.lft(result.K), result.gamma, target, CERT)
    assert np.all(np.isfinite(result.K.A)) and np.all(np.isfinite(result.K.D))


def assert_lmi_certificate(P: control.StateSpace, nmeas: int, ncon: int, result) -> None:
    """The returned X, Y satisfy the projected H∞ LMIs and the coupling condition (numpy)."""
    b = partition(P, nmeas, ncon)
    N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
    level = result.gamma_lmi * (1 + result.diagnostics.backoff)
    F_X, F_Y = projected_lmis(
        b.A, b.B1, b.C1, b.D11, N_X, N_Y, result.X, result.Y, level, discrete=b.is_discrete
    )
    n = b.n
    coupling = np.block([[result.X, np.eye(n)], [np.eye(n), result.Y]])
    rel = tol("CLARABEL", "lmi_eig_rel")
    for F in (F_X, F_Y):
        assert np.linalg.eigvalsh(F).max() <= rel * np.linalg.norm(F, 2)
    assert np.linalg.eigvalsh(coupling).min() >= -rel * np.linalg.norm(coupling, 2)


def test_sgc_example7_lmi_riccati_and_slicot_agree() -> None:
    """Scherer–Gahinet–Chilali 1997, Example 7: γ_opt ≈ 9.508 (reference README)."""
    P = sgc_example7("hinf")
    lmi = hinfsyn(P, 1, 1, method="lmi")
    ric = hinfsyn(P, 1, 1, method="riccati")
    assert lmi.gamma_lmi == pytest.approx(9.508, abs=1e-3)
    assert ric.gamma_lmi == pytest.approx(9.508, abs=1e-3)
    assert_proven_level_near(lmi, ric.gamma_lmi, LMI_VS_RICCATI)
    assert lmi.status is SynthesisStatus.OPTIMAL and ric.status is SynthesisStatus.OPTIMAL
    assert_certified(P, lmi)
    assert_certified(P, ric)
    assert_lmi_certificate(P, 1, 1, lmi)
    pytest.importorskip("slycot", reason="SLICOT peer (python-control hinfsyn) not installed")
    _, _, gamma_slicot, _ = control.hinfsyn(P, 1, 1)
    assert ric.gamma_lmi == pytest.approx(gamma_slicot, rel=1e-6)


def test_riccati_controller_matches_closed_loop_convention_of_python_control() -> None:
    """u = K y and closed loop P.lft(K), exactly as python-control's hinfsyn returns CL."""
    pytest.importorskip("slycot", reason="SLICOT peer (python-control hinfsyn) not installed")
    P = random_plant(4, 0)
    K, CL, _, _ = control.hinfsyn(P, 1, 1)
    for w in (0.1, 1.0, 10.0):
        assert np.allclose(control.evalfr(CL, 1j * w), control.evalfr(P.lft(K), 1j * w))


def test_skogestad_postlethwaite_example_2_11_mixed_sensitivity() -> None:
    """S/KS design of S&P Example 2.11: γ_opt ≈ 1.37 ± 0.01 (D11 ≠ 0), by LMI and by the
    general (D11 ≠ 0) Glover–Doyle formulas, ZDG Thm 17.1."""
    P = sp_example_2_11()
    result = hinfsyn(P, 1, 1)
    assert result.gamma == pytest.approx(1.37, abs=0.01)
    assert_certified(P, result)
    assert_lmi_certificate(P, 1, 1, result)
    ric = hinfsyn(P, 1, 1, method="riccati")
    assert ric.gamma == pytest.approx(1.37, abs=0.01)
    assert_certified(P, ric)
    # Since the re-centred level solve its X, Y prove a level 4.7e-6 above the Riccati optimum
    # (the first solve alone stalled 2.8e-4 above it).
    assert_proven_level_near(result, ric.gamma_lmi, LMI_VS_RICCATI)


@pytest.mark.parametrize(("order", "seed"), [(4, 0), (6, 2), (8, 4), (10, 6)])
def test_random_plants_lmi_at_most_riccati(order: int, seed: int) -> None:
    P = random_plant(order, seed)
    lmi = hinfsyn(P, 1, 1)
    ric = hinfsyn(P, 1, 1, method="riccati")
    assert_certified(P, lmi)
    assert_certified(P, ric)
    assert_proven_level_near(lmi, ric.gamma_lmi, LMI_VS_RICCATI)


# Every COMPleib problem of the shared set except AC4 is singular (D12/D21 rank-deficient).
COMPLEIB_SINGULAR = (
    "AC1", "AC2", "AC3", "AC6", "HE1", "HE2", "REA1", "REA2", "DIS1", "DIS2",
    "DIS3", "DIS4", "NN1", "NN2", "NN3", "NN4", "NN5", "NN8", "NN9",
)  # fmt: skip


@pytest.mark.parametrize("name", COMPLEIB_SINGULAR)
def test_compleib_singular_problems_give_certified_controllers(compleib, name: str) -> None:
    P, nmeas, ncon = compleib_plant(compleib[name])
    result = hinfsyn(P, nmeas, ncon)
    # Singular: the optimum is an infimum; an inaccurate optimal-level solve is said so first.
    assert result.status in (
        SynthesisStatus.SUBOPTIMAL_SINGULAR,
        SynthesisStatus.OPTIMAL_INACCURATE,
    )
    assert "rank" in " ".join(result.diagnostics.assumptions_violated)
    assert_certified(P, result)
    with pytest.raises(AssumptionViolation, match="rank"):
        hinfsyn(P, nmeas, ncon, method="riccati")


def test_compleib_ac4_regular_with_d11(compleib) -> None:
    """AC4 (D12, D21 full rank, D11 ≠ 0): certified, and within the certificate tolerance of
    SLICOT's level when SLICOT's own controller is certified (measured: LMI 4.8e-4 above it; the
    optimum needs controller poles near -2e8, i.e. very large LMI variables)."""
    P, nmeas, ncon = compleib_plant(compleib["AC4"])
    result = hinfsyn(P, nmeas, ncon)
    # Regular, but Clarabel's verdict on its level solve is roundoff-sensitive here (the cached
    # DPP form stops at OPTIMAL_INACCURATE where the one-off form converged); either is said.
    assert result.status in (SynthesisStatus.OPTIMAL, SynthesisStatus.OPTIMAL_INACCURATE)
    assert_certified(P, result)
    assert_lmi_certificate(P, nmeas, ncon, result)
    pytest.importorskip("slycot", reason="SLICOT peer (python-control hinfsyn) not installed")
    K, _, _, _ = control.hinfsyn(P, nmeas, ncon)
    cl = P.lft(K)
    if np.max(np.linalg.eigvals(cl.A).real) < 0:
        assert result.gamma_lmi <= hinfnorm(cl).norm * (1 + CERT)


def test_suboptimal_level_is_met_and_infeasible_level_is_reported() -> None:
    P = sgc_example7("hinf")
    result = hinfsyn(P, 1, 1, gamma=12.0)
    assert result.status is SynthesisStatus.SUBOPTIMAL
    assert result.gamma_lmi == pytest.approx(9.508, abs=1e-3)  # the optimum is reported too
    cl = P.lft(result.K)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    assert hinfnorm(cl).norm == pytest.approx(result.gamma, rel=1e-8)
    assert result.gamma <= 12.0 * (1 + CERT)
    assert_lmi_certificate(P, 1, 1, result)
    # A level a hair above the optimum (what a largest-weight search asks for) still works.
    tight = hinfsyn(P, 1, 1, gamma=result.gamma_lmi * (1 + 2e-4))
    assert tight.gamma <= result.gamma_lmi * (1 + 2e-4) * (1 + CERT)
    with pytest.raises(InfeasibleLMI) as info:
        hinfsyn(P, 1, 1, gamma=9.0)
    assert info.value.gamma == 9.0
    assert info.value.optimal_level == pytest.approx(9.508, abs=1e-3)
    with pytest.raises(RiccatiInfeasible, match="Riccati γ-test failed at gamma = 9") as ric:
        hinfsyn(P, 1, 1, gamma=9.0, method="riccati")
    assert isinstance(ric.value, InfeasibleLMI) and ric.value.proven_infeasible
    assert ric.value.optimal_level == pytest.approx(9.508, abs=1e-3)
    assert "ρ(X∞Y∞)" in ric.value.condition or "stabilising" in ric.value.condition


def test_riccati_level_zero_plant_ends_at_the_absolute_floor() -> None:
    """ẋ = −x + w + u, z = x + u, y = x + w: level 0 (analytic).

    w = y − x, so the observer x̂' = −2x̂ + y + u copies x exactly (error e' = −2e) and
    u = −x̂ gives z ≡ 0.

    The bisection's lower end stays 0, so only the absolute floor ends it (it used to halve γ
    until γ² underflowed and NaN reached the Schur form).  The central controller is exact:
    its closed loop, recomputed, has norm ~1e-16.
    """
    P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
    result = hinfsyn(P, 1, 1, method="riccati")
    assert result.gamma_lmi <= 2e-12  # the floor: 1e-12 of the first feasible bound (1)
    assert hinfnorm(P.lft(result.K)).norm <= 1e-12
    assert np.all(np.isfinite(result.K.A)) and np.all(np.isfinite(result.K.D))
    with pytest.raises(RiccatiInfeasible, match="gamma too small to test"):
        hinfsyn(P, 1, 1, gamma=1e-200, method="riccati")


def test_discrete_synthesis_matches_continuous_under_tustin() -> None:
    """Tustin preserves the optimal level; the discrete LMIs (not a bilinear map) reach it."""
    P = sgc_example7("hinf")
    Pd = control.c2d(P, 0.05, "tustin")
    result = hinfsyn(Pd, 1, 1)
    assert result.K.dt == pytest.approx(0.05)
    # Against the continuous Riccati optimum (9.5081, the published 9.508): 1.5e-5 measured.
    assert_proven_level_near(result, hinfsyn(P, 1, 1, method="riccati").gamma_lmi, LMI_VS_RICCATI)
    cl = Pd.lft(result.K)
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
    level = result.gamma_lmi * (1 + result.diagnostics.backoff)
    assert_hinf_certified(cl, hinfnorm(cl).norm, level, CERT)
    assert_lmi_certificate(Pd, 1, 1, result)


def test_nonzero_d22_is_loop_shifted() -> None:
    P0 = sgc_example7("hinf")
    D = np.array(P0.D, dtype=float)
    D[-1, -1] = 0.5
    P = control.ss(P0.A, P0.B, P0.C, D)
    result = hinfsyn(P, 1, 1)
    # D22 does not change the optimum: the D22 = 0 plant's Riccati level.
    assert_proven_level_near(result, hinfsyn(P0, 1, 1, method="riccati").gamma_lmi, LMI_VS_RICCATI)
    assert_certified(P, result)


def test_bad_input_is_rejected_with_the_argument_named() -> None:
    P = sgc_example7("hinf")
    with pytest.raises(PartitionError, match="nmeas"):
        hinfsyn(P, 3, 1)
    with pytest.raises(PartitionError, match="ncon"):
        hinfsyn(P, 1, 0)
    with pytest.raises(PartitionError, match="P"):
        hinfsyn(control.tf([1.0], [1.0, 1.0]), 1, 1)
    with pytest.raises(ValueError, match="method"):
        hinfsyn(P, 1, 1, method="newton")
    A = np.array(P.A, dtype=float)
    A[0, 0] = np.nan
    with pytest.raises(NonFiniteData, match="A"):
        hinfsyn(control.ss(A, P.B, P.C, P.D), 1, 1)


def test_unstabilizable_and_undetectable_plants_are_rejected() -> None:
    P = sgc_example7("hinf")
    A = scipy.linalg.block_diag(np.array(P.A), [[1.0]])  # an unstable mode nothing touches
    B = np.vstack([np.array(P.B), [[1.0, 0.0]]])  # driven by w only
    C = np.hstack([np.array(P.C), [[0.0], [0.0], [1.0]]])
    with pytest.raises(NotStabilizable) as info:
        hinfsyn(control.ss(A, B, C, P.D), 1, 1)
    assert info.value.pair == "(A, B2)" and info.value.modes == [1.0]
    B = np.vstack([np.array(P.B), [[0.0, 1.0]]])
    C = np.hstack([np.array(P.C), [[1.0], [0.0], [0.0]]])  # seen by z only
    with pytest.raises(NotStabilizable) as info:
        hinfsyn(control.ss(A, B, C, P.D), 1, 1)
    assert info.value.pair == "(C2, A)"


def test_pole_region_keeps_a_near_optimal_design_slow() -> None:
    """On this plant the unconstrained near-optimal controller has a pole near −1.1e3 rad/s
    (above a 2 ms loop's Nyquist rate); a disk of radius 60 rad/s keeps every closed-loop
    pole inside it (and here the controller's too) at the same certified level."""
    from lmi_design.lmi_synthesis import hinfsyn_lmi
    from lmi_design.regions import disk

    P = random_plant(4, 0)
    free = hinfsyn(P, 1, 1)
    assert np.abs(np.linalg.eigvals(free.K.A)).max() > 500.0
    slow = hinfsyn_lmi(P, 1, 1, pole_region=disk(0.0, 60.0))
    assert_certified(P, slow)
    assert np.abs(np.linalg.eigvals(P.lft(slow.K).A)).max() < 60.0
    assert np.abs(np.linalg.eigvals(slow.K.A)).max() < 60.0
    assert slow.gamma <= free.gamma * (1 + 4 * CERT)
    with pytest.raises(ValueError, match="pole_region"):
        hinfsyn_lmi(P, 1, 1, pole_region=60.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pole_region"):
        hinfsyn(P, 1, 1, method="riccati", pole_region=disk(0.0, 60.0))
    again = hinfsyn(P, 1, 1, pole_region=disk(0.0, 60.0))  # the public entry forwards it
    assert np.abs(np.linalg.eigvals(P.lft(again.K).A)).max() < 60.0
