"""Mixed H2/H∞ output feedback with LMI pole regions (Scherer, Gahinet & Chilali 1997).

Independent answers: the published H2 optimum of SGC Example 7 (7.74835, reference README),
the Riccati H∞ and H2 optima (no controller beats either), the discrete DARE H2 optimum, and the
closed loops recomputed here (norms, poles against the region geometry written out by hand).
"""

from __future__ import annotations

import itertools

import control
import numpy as np
import pytest

from lmi_design import (
    CertificateFailed,
    InfeasibleLMI,
    MixedResult,
    PartitionError,
    conic_sector,
    disk,
    h2norm,
    h2syn,
    half_plane,
    hinfnorm,
    hinfsyn,
    mixed_h2_hinf,
)
from tests.lmi_design.peer_norms import assert_hinf_certified
from tests.lmi_design.problems import random_plant, sgc_example7
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")
H2_REL = tol("CLARABEL", "h2_rel")
SGC7_H2 = 7.74835  # Scherer, Gahinet & Chilali 1997, Example 7 (rtol 1e-4)
SGC7_HINF = 9.508  # ibid., computed optimum (≈)


@pytest.fixture(scope="module")
def sgc7() -> tuple[control.StateSpace, control.StateSpace]:
    return sgc_example7("h2"), sgc_example7("hinf")


@pytest.fixture(scope="module")
def free_at_20(sgc7) -> MixedResult:
    """The mixed design at γ = 20 without pole regions (shared by the region tests)."""
    P2, Pinf = sgc7
    return mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=20.0)


def assert_certified(P2: control.StateSpace, Pinf: control.StateSpace, r: MixedResult) -> None:
    """Both loops recomputed here: stable, ‖T∞‖∞ ≤ γ(1 + tol), ‖T₂‖₂ ≤ ν(1 + tol)."""
    cl_inf, cl_2 = Pinf.lft(r.K), P2.lft(r.K)
    discrete = bool(P2.dt)
    poles = np.linalg.eigvals(np.asarray(cl_inf.A))
    assert np.max(np.abs(poles)) < 1 if discrete else np.max(poles.real) < 0
    assert np.allclose(np.sort_complex(poles), np.sort_complex(r.poles))
    assert_hinf_certified(cl_inf, r.gamma, r.gamma_bound, CERT)
    h2_cl = h2norm(cl_2)
    assert h2_cl == pytest.approx(r.h2, rel=1e-8)
    assert h2_cl <= r.h2_bound * (1 + CERT)
    assert r.h2_lmi <= r.h2_bound


def test_loose_hinf_bound_recovers_the_h2_optimum(sgc7) -> None:
    P2, Pinf = sgc7
    r = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=1e4)
    assert_certified(P2, Pinf, r)
    assert r.h2 == pytest.approx(SGC7_H2, rel=H2_REL)
    assert SGC7_H2 * (1 - H2_REL) <= r.h2_lmi <= SGC7_H2 * (1 + CERT)
    # The H2-optimal loop has ‖T∞‖∞ ≈ 23.6: the loose bound is inactive.
    assert r.gamma > 20.0


def test_tightening_the_hinf_bound_raises_the_h2_cost_monotonically(sgc7) -> None:
    P2, Pinf = sgc7
    h2_opt = h2syn(P2, 1, 1, method="riccati").h2
    hinf_opt = hinfsyn(Pinf, 1, 1, method="riccati").gamma_lmi
    assert hinf_opt == pytest.approx(SGC7_HINF, abs=1e-3)
    levels = (100.0, 20.0, 12.0, 9.6)
    results = [mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=g) for g in levels]
    for r in results:
        assert_certified(P2, Pinf, r)
        assert r.h2 >= h2_opt * (1 - 1e-9)  # nobody beats the H2 optimum ...
        assert r.gamma >= hinf_opt * (1 - 1e-9)  # ... or the H∞ optimum
    bounds = [r.h2_lmi for r in results]
    assert all(a < b for a, b in itertools.pairwise(bounds)), bounds
    assert bounds[-1] > 3.0 * SGC7_H2  # near γ_opt = 9.508 the common-Lyapunov cost blows up


@pytest.mark.parametrize(
    ("regions", "inside"),
    [
        pytest.param((half_plane(1.0),), lambda z: z.real < -1.0, id="half-plane"),
        pytest.param((disk(-5.0, 5.0),), lambda z: abs(z + 5.0) < 5.0, id="disk"),
        pytest.param(
            (conic_sector(np.pi / 4),), lambda z: abs(z.imag) < -z.real, id="sector-45deg"
        ),
        pytest.param(
            (half_plane(0.5), disk(-4.0, 6.0), conic_sector(np.pi / 3)),
            lambda z: z.real < -0.5 and abs(z + 4.0) < 6.0 and abs(z.imag) < -z.real * np.sqrt(3),
            id="all-three",
        ),
    ],
)
def test_pole_regions_are_met_at_a_price(sgc7, free_at_20, regions, inside) -> None:
    P2, Pinf = sgc7
    free = free_at_20
    r = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=20.0, regions=regions)
    assert_certified(P2, Pinf, r)
    poles = np.linalg.eigvals(np.asarray(Pinf.lft(r.K).A))
    assert all(inside(z) for z in poles), poles
    assert not all(inside(z) for z in free.poles)  # the region is active ...
    assert r.h2_lmi >= free.h2_lmi * (1 - 1e-6)  # ... and costs H2 performance


def test_hinf_only_with_a_region_minimises_gamma(sgc7) -> None:
    _, Pinf = sgc7
    free = mixed_h2_hinf(1, 1, hinf_plant=Pinf)
    assert free.gamma_bound == pytest.approx(
        SGC7_HINF, abs=tol("CLARABEL", "mixed_hinf_bound_vs_published_abs")
    )
    assert free.gamma <= free.gamma_bound * (1 + CERT)
    placed = mixed_h2_hinf(1, 1, hinf_plant=Pinf, regions=(half_plane(2.0),))
    assert placed.poles.real.max() < -2.0
    cl = Pinf.lft(placed.K)
    assert_hinf_certified(cl, hinfnorm(cl).norm, placed.gamma_bound, CERT)
    assert placed.gamma_bound > free.gamma_bound


def test_discrete_mixed_design_recovers_the_dare_optimum_and_a_z_plane_disk() -> None:
    dt = 0.05
    P2 = control.c2d(sgc_example7("h2"), dt, "zoh")
    Pinf = control.c2d(sgc_example7("hinf"), dt, "zoh")
    dare = h2syn(P2, 1, 1, method="riccati").h2
    loose = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=1e3)
    assert loose.K.dt == pytest.approx(dt)
    assert_certified(P2, Pinf, loose)
    assert dare * (1 - H2_REL) <= loose.h2_lmi <= dare * (1 + CERT)
    r = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=20.0, regions=(disk(0.0, 0.9),))
    assert_certified(P2, Pinf, r)
    assert np.abs(np.linalg.eigvals(np.asarray(Pinf.lft(r.K).A))).max() < 0.9


def test_bad_input_and_an_infeasible_bound(sgc7) -> None:
    P2, Pinf = sgc7
    with pytest.raises(PartitionError, match="hinf_plant/h2_plant"):
        mixed_h2_hinf(1, 1)
    with pytest.raises(PartitionError, match="gamma"):
        mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf)
    with pytest.raises(PartitionError, match="gamma"):
        mixed_h2_hinf(1, 1, h2_plant=P2, gamma=10.0)
    with pytest.raises(PartitionError, match="gamma"):
        mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=-1.0)
    with pytest.raises(PartitionError, match="regions"):
        mixed_h2_hinf(1, 1, h2_plant=P2, regions=(-1.0,))  # type: ignore[arg-type]
    A = np.array(P2.A, dtype=float)
    A[0, 0] += 1.0
    with pytest.raises(PartitionError, match="same A"):
        mixed_h2_hinf(1, 1, h2_plant=control.ss(A, P2.B, P2.C, P2.D), hinf_plant=Pinf, gamma=20.0)
    with pytest.raises(InfeasibleLMI):
        mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=9.0)  # below γ_opt ≈ 9.508


def test_nonzero_d22_is_loop_shifted(sgc7) -> None:
    """``D22`` does not change what a controller can achieve: same cost, certified loops."""
    P2, Pinf = sgc7
    shifted = []
    for P in (P2, Pinf):
        D = np.array(P.D, dtype=float)
        D[-1, -1] = 0.5
        shifted.append(control.ss(P.A, P.B, P.C, D))
    r = mixed_h2_hinf(1, 1, h2_plant=shifted[0], hinf_plant=shifted[1], gamma=12.0)
    assert_certified(shifted[0], shifted[1], r)
    plain = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=12.0)
    assert r.h2_lmi == pytest.approx(plain.h2_lmi, rel=CERT)


def test_random_two_channel_plant_near_the_hinf_optimum() -> None:
    """Seeded random plant (order 4) at 1.05 γ_opt: its rebuild stalled (solver_error at every
    back-off) before the controller variables were penalised (as in the H∞ rebuild)."""
    Pinf = random_plant(4, 6)
    rng = np.random.default_rng(106)
    C, D = np.array(Pinf.C), np.array(Pinf.D)
    C2 = np.vstack([rng.standard_normal((1, 4)), np.zeros((1, 4)), C[-1:]])
    D2 = np.vstack([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], D[-1:]])
    P2 = control.ss(Pinf.A, Pinf.B, C2, D2)
    hinf_opt = hinfsyn(Pinf, 1, 1, method="riccati").gamma_lmi
    r = mixed_h2_hinf(1, 1, h2_plant=P2, hinf_plant=Pinf, gamma=1.05 * hinf_opt)
    assert_certified(P2, Pinf, r)
    assert r.gamma >= hinf_opt * (1 - 1e-9)
    assert r.h2 >= h2syn(P2, 1, 1, method="riccati").h2 * (1 - 1e-9)


def test_hinf_only_level_below_what_the_regions_allow_raises_with_the_level(sgc7) -> None:
    """H∞ only at γ = 12 with all poles in Re s < −20: the relaxation's ratio γ_min/γ > 1 must
    raise InfeasibleLMI naming γ_min = γ·ratio (> 12; ≥ the region-free optimum 9.508), not fail
    later with a CertificateFailed."""
    _, Pinf = sgc7
    with pytest.raises(InfeasibleLMI) as info:
        mixed_h2_hinf(1, 1, hinf_plant=Pinf, gamma=12.0, regions=(half_plane(20.0),))
    assert info.value.gamma == 12.0
    assert info.value.optimal_level is not None and info.value.optimal_level > 12.0
    free = mixed_h2_hinf(1, 1, hinf_plant=Pinf, gamma=12.0)
    assert_certified_hinf_only(Pinf, free)


def test_hinf_only_certificate_failure_reports_a_level_not_a_ratio(sgc7, monkeypatch) -> None:
    """Every certificate forced to fail: the reported target is γ_min·(1 + rtol) ≈ 9.508, the
    region-free optimum (Riccati), not the ratio γ_min/γ ≈ 0.475 of the 1/γ-scaled plant."""
    import dataclasses

    import lmi_design.mixed as mixed_module

    _, Pinf = sgc7
    ric = hinfsyn(Pinf, 1, 1, method="riccati")
    original = mixed_module._certify

    def failing(*args, **kwargs):
        check = original(*args, **kwargs)
        return None if check is None else dataclasses.replace(check, passed=False)

    monkeypatch.setattr(mixed_module, "_certify", failing)
    with pytest.raises(CertificateFailed) as info:
        mixed_h2_hinf(1, 1, hinf_plant=Pinf, gamma=20.0)
    assert info.value.gamma_target == pytest.approx(ric.gamma_lmi, rel=1e-2)


def assert_certified_hinf_only(Pinf: control.StateSpace, r: MixedResult) -> None:
    assert_hinf_certified(Pinf.lft(r.K), r.gamma, r.gamma_bound, CERT)
