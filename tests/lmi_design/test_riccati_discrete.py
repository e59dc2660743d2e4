"""Discrete-time Riccati H∞ (bilinear map, Glover–Doyle general formulas) against independent answers.

Peers: python-control's Tustin ``c2d`` (for the map), the discrete bounded-real-lemma LMIs
(``hinfsyn(P_d, method="lmi")``), SLICOT's continuous ``hinfsyn`` (for plants with ``D11 ≠ 0``,
reached through the discrete path), and the closed loop recomputed in discrete time.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from lmi_design import AssumptionViolation, InfeasibleLMI, SynthesisStatus, hinfnorm, hinfsyn, sigma
from lmi_design.bilinear import statespace_to_discrete, to_continuous, to_discrete
from tests.lmi_design.peer_norms import assert_hinf_certified, assert_proven_level_near
from tests.lmi_design.problems import compleib_plant, random_plant, sgc_example7, sp_example_2_11
from tests.solver_tolerances import tol

CERT = tol("CLARABEL", "certificate_rel")
LMI_VS_RICCATI = tol("CLARABEL", "gamma_lmi_vs_riccati_rel")


def _random_discrete_d11(seed: int, dt: float = 0.1) -> control.StateSpace:
    """ZOH-sampled random plant, 2 y, 1 u, 3 w, 3 z, with random D11, D12, D21, D22 ≠ 0."""
    rng = np.random.default_rng(seed)
    n, m1, p1, m2, p2 = 5, 3, 3, 1, 2
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() - 0.3) * np.eye(n)
    P = control.ss(A, rng.standard_normal((n, m1 + m2)), rng.standard_normal((p1 + p2, n)),
                   0.5 * rng.standard_normal((p1 + p2, m1 + m2)))  # fmt: skip
    Pd = control.c2d(P, dt, "zoh")
    return control.ss(Pd.A, Pd.B, Pd.C, np.asarray(Pd.D) + 0.3 * rng.standard_normal(P.D.shape), dt)


def assert_certified_discrete(P: control.StateSpace, result) -> None:
    """Stable in discrete time, norm recomputed, bounded by a dense sweep up to Nyquist."""
    cl = P.lft(result.K)
    assert cl.dt == pytest.approx(P.dt)
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
    norm = hinfnorm(cl).norm
    assert norm == pytest.approx(result.gamma, rel=1e-8)
    assert norm <= result.gamma_lmi * (1 + result.diagnostics.backoff) * (1 + CERT)
    sweep = sigma(cl, np.linspace(0.0, np.pi / P.dt, 4001))[:, 0].max()
    # Evaluating G(e^{jθ}) next to a pole at |z| = 0.99999 (S&P 2.11 sampled at 0.01 s) is
    # itself accurate to ~1e-8 only (measured spread of σ̄ near θ = 0: 4e-8).
    assert sweep <= norm * (1 + 1e-7)


def test_bilinear_map_is_tustin_and_inverts_exactly() -> None:
    rng = np.random.default_rng(0)
    A, B = 0.4 * rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    C, D = rng.standard_normal((3, 4)), rng.standard_normal((3, 2))
    dt = 0.1
    Ac, Bc, Cc, Dc = to_continuous(A, B, C, D, dt)
    # python-control's Tustin discretisation of the image gives back the original response.
    back = control.c2d(control.ss(Ac, Bc, Cc, Dc), dt, "tustin")
    for theta in (0.2, 1.1, 3.0):
        z = np.exp(1j * theta)
        assert np.allclose(control.evalfr(back, z), D + C @ np.linalg.solve(z * np.eye(4) - A, B))
    for M, M0 in zip(to_discrete(Ac, Bc, Cc, Dc, dt), (A, B, C, D), strict=True):
        assert np.allclose(M, M0, atol=1e-12)
    with pytest.raises(AssumptionViolation, match="z = -1"):
        to_continuous(-np.eye(2), B[:2], C[:, :2], D, dt)
    with pytest.raises(ValueError, match="sample_time_s"):
        statespace_to_discrete(control.ss(Ac, Bc, Cc, Dc), 0.0)


@pytest.mark.parametrize("dt", [0.05, 0.5])
def test_tustin_image_of_sgc7_keeps_the_continuous_riccati_optimum(dt: float) -> None:
    """Tustin preserves the H∞ norm of every closed loop, hence the optimal level."""
    P = sgc_example7("hinf")
    continuous = hinfsyn(P, 1, 1, method="riccati")
    Pd = control.c2d(P, dt, "tustin")
    result = hinfsyn(Pd, 1, 1, method="riccati")
    assert result.K.dt == pytest.approx(dt)
    assert result.gamma_lmi == pytest.approx(continuous.gamma_lmi, rel=1e-8)
    assert result.gamma_lmi == pytest.approx(9.508, abs=1e-3)
    assert result.status is SynthesisStatus.OPTIMAL
    assert_certified_discrete(Pd, result)


@pytest.mark.parametrize(
    "plant",
    [
        pytest.param(lambda: control.c2d(sgc_example7("hinf"), 0.05, "zoh"), id="sgc7-zoh"),
        pytest.param(lambda: control.c2d(random_plant(5, 3), 0.5, "zoh"), id="random5-zoh"),
        pytest.param(lambda: _random_discrete_d11(5), id="d11-d22-mimo"),
    ],
)
def test_discrete_riccati_agrees_with_the_discrete_lmi(plant) -> None:
    """Two independent characterisations: Riccati on the bilinear image vs the discrete bounded-real-lemma LMIs."""
    Pd = plant()
    nmeas = 2 if Pd.noutputs == 5 else 1
    ric = hinfsyn(Pd, nmeas, 1, method="riccati")
    lmi = hinfsyn(Pd, nmeas, 1, method="lmi")
    assert_certified_discrete(Pd, ric)
    assert_proven_level_near(lmi, ric.gamma_lmi, LMI_VS_RICCATI)
    # The Riccati level is the infimum: no certified LMI controller beats it.
    assert lmi.gamma >= ric.gamma_lmi * (1 - 1e-9)


def test_d11_formulas_match_slicot_through_the_discrete_path(compleib) -> None:
    """AC4 and S&P 2.11 have D11 ≠ 0: their Tustin images exercise the general formulas, and the
    level must be SLICOT's continuous optimum (S&P: 1.37 ± 0.01, reference README). SLICOT's
    SB10FD central controller on the continuous plant meets γ(1 + 1e-6) and fails γ(1 − 1e-6)."""
    slycot = pytest.importorskip("slycot", reason="SLICOT (slycot) not installed")
    P, nmeas, ncon = compleib_plant(compleib["AC4"])
    for plant, ny, nu in ((P, nmeas, ncon), (sp_example_2_11(), 1, 1)):
        Pd = control.c2d(plant, 0.01, "tustin")
        result = hinfsyn(Pd, ny, nu, method="riccati")
        assert_certified_discrete(Pd, result)
        level = result.gamma_lmi
        A, B, C, D = (np.asarray(M, dtype=float) for M in (plant.A, plant.B, plant.C, plant.D))
        args = (A.shape[0], B.shape[1], C.shape[0], nu, ny)
        for factor, meets in ((1 + 1e-6, True), (1 - 1e-6, False)):
            out = slycot.sb10fd(*args, level * factor, A, B, C, D)
            norm = hinfnorm(plant.lft(control.ss(*out[:4]))).norm
            # 1e-5: σ̄ of the stiff S&P 2.11 loop (poles −1e-3 … −4.4e6) scatters by 2e-6 from
            # one frequency to the next near 1e-3 rad/s; below the level the loop is unstable.
            assert (norm <= level * factor * (1 + 1e-5)) is meets, (factor, norm / level)
    assert level == pytest.approx(1.37, abs=0.01)  # the last plant is S&P 2.11


def test_discrete_suboptimal_level_and_bad_input() -> None:
    Pd = control.c2d(sgc_example7("hinf"), 0.05, "zoh")
    result = hinfsyn(Pd, 1, 1, method="riccati", gamma=12.0)
    assert result.status is SynthesisStatus.SUBOPTIMAL
    cl = Pd.lft(result.K)
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
    assert_hinf_certified(cl, hinfnorm(cl).norm, 12.0, CERT)
    with pytest.raises(InfeasibleLMI):
        hinfsyn(Pd, 1, 1, method="riccati", gamma=9.0)
    # A plant pole at z = −1 has no bilinear image.
    A = np.diag([-1.0, 0.5])
    B = np.array([[1.0, 1.0], [1.0, 0.0]])
    P_bad = control.ss(A, np.hstack([B[:, :1], B[:, 1:]]), [[1.0, 1.0], [0.0, 0.0], [1.0, 0.0]],
                       [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]], 0.1)  # fmt: skip
    with pytest.raises(AssumptionViolation, match="z = -1"):
        hinfsyn(P_bad, 1, 1, method="riccati")


@pytest.mark.parametrize(
    ("plant", "nmeas"),
    [
        pytest.param(lambda: control.c2d(sgc_example7("hinf"), 0.05, "zoh"), 1, id="sgc7-zoh"),
        pytest.param(lambda: _random_discrete_d11(5), 2, id="d11-d22-mimo"),
    ],
)
def test_discrete_optimum_is_slicot_sb10dd_feasibility_boundary(plant, nmeas: int) -> None:
    """SLICOT's SB10DD solves the discrete problem directly (discrete Riccati equations, no
    bilinear map): it must accept γ_opt(1 + 1e-6) and refuse γ_opt(1 − 1e-6)."""
    slycot = pytest.importorskip("slycot", reason="SLICOT (slycot) not installed")
    Pd = plant()
    level = hinfsyn(Pd, nmeas, 1, method="riccati").gamma_lmi
    A, B, C, D = (np.asarray(M, dtype=float) for M in (Pd.A, Pd.B, Pd.C, Pd.D))
    args = (A.shape[0], B.shape[1], C.shape[0], 1, nmeas)
    out = slycot.sb10dd(*args, level * (1 + 1e-6), A, B, C, D)
    K = control.ss(out[1], out[2], out[3], out[4], Pd.dt)
    cl = Pd.lft(K)
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
    assert hinfnorm(cl).norm <= level * (1 + 1e-6)
    with pytest.raises(slycot.exceptions.SlycotArithmeticError, match="gamma"):
        slycot.sb10dd(*args, level * (1 - 1e-6), A, B, C, D)
