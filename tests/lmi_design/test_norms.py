"""hinfnorm / h2norm / sigma against closed forms, dense sweeps and python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from lmi_design.norms import h2norm, hinfnorm, is_stable, sigma


def _random_stable(order: int, seed: int, dt: float = 0.0) -> control.StateSpace:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((order, order))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(order)
    sys = control.ss(A, rng.standard_normal((order, 2)), rng.standard_normal((3, order)),
                     rng.standard_normal((3, 2)))  # fmt: skip
    return control.c2d(sys, dt) if dt else sys


def test_second_order_resonance_closed_form() -> None:
    """``1/(s² + 2ζs + 1)``: peak ``1/(2ζ√(1 − ζ²))`` at ``ω = √(1 − 2ζ²)`` (ζ < 1/√2)."""
    zeta = 0.1
    result = hinfnorm(control.ss(control.tf([1.0], [1.0, 2 * zeta, 1.0])))
    assert result.norm == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-9)
    assert result.peak_frequency_rad_s == pytest.approx(np.sqrt(1 - 2 * zeta**2), rel=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_continuous_norm_bounds_a_dense_sweep_and_matches_python_control(seed: int) -> None:
    sys = _random_stable(6, seed)
    result = hinfnorm(sys)
    omega = np.concatenate([[0.0], np.logspace(-3, 3, 4000)])
    sweep = sigma(sys, omega)[:, 0].max()
    # The sweep is a lower bound; the level-set iteration is accurate to 1e-9.
    assert sweep <= result.norm * (1 + 1e-9)
    assert result.norm == pytest.approx(sweep, rel=1e-4)
    assert sigma(sys, [result.peak_frequency_rad_s])[0, 0] == pytest.approx(result.norm, rel=1e-8)
    assert result.norm == pytest.approx(control.norm(sys, "inf"), rel=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_discrete_norm_bounds_a_sweep_up_to_nyquist(seed: int) -> None:
    dt = 0.1
    sysd = _random_stable(5, seed, dt)
    result = hinfnorm(sysd)
    omega = np.linspace(0.0, np.pi / dt, 20001)
    sweep = sigma(sysd, omega)[:, 0].max()
    assert sweep <= result.norm * (1 + 1e-9)
    assert result.norm == pytest.approx(sweep, rel=1e-4)
    assert 0.0 <= result.peak_frequency_rad_s <= np.pi / dt + 1e-9


def test_discrete_norm_of_tustin_map_equals_continuous_norm() -> None:
    """The bilinear map preserves the H∞ norm exactly (frequency is only warped)."""
    sys = _random_stable(5, 11)
    assert hinfnorm(control.c2d(sys, 0.05, "tustin")).norm == pytest.approx(
        hinfnorm(sys).norm, rel=1e-8
    )


def test_unstable_system_has_infinite_norms() -> None:
    sys = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    assert hinfnorm(sys).norm == np.inf
    assert np.isnan(hinfnorm(sys).peak_frequency_rad_s)
    assert h2norm(sys) == np.inf
    assert hinfnorm(control.ss([[1.5]], [[1.0]], [[1.0]], [[0.0]], 0.1)).norm == np.inf


def test_h2_norm_closed_forms() -> None:
    """``1/(s + a)``: ‖·‖₂ = 1/√(2a); ``b/(z − p)``: ‖·‖₂ = |b|/√(1 − p²)."""
    a = 3.0
    assert h2norm(control.ss([[-a]], [[1.0]], [[1.0]], [[0.0]])) == pytest.approx(
        1 / np.sqrt(2 * a), rel=1e-12
    )
    p, bval = 0.6, 2.0
    assert h2norm(control.ss([[p]], [[bval]], [[1.0]], [[0.0]], 1.0)) == pytest.approx(
        abs(bval) / np.sqrt(1 - p**2), rel=1e-12
    )
    assert h2norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[1.0]])) == np.inf


def test_h2_norm_matches_python_control() -> None:
    sys = _random_stable(6, 3)
    sys = control.ss(sys.A, sys.B, sys.C, np.zeros_like(sys.D))
    assert h2norm(sys) == pytest.approx(control.norm(sys, 2), rel=1e-8)


def test_discrete_pencil_iteration_closed_forms() -> None:
    """``b/(z − a)`` peaks at θ = 0 with ``b/(1 − a)``; the FIR ``1 + z⁻¹`` at θ = 0 with 2;
    ``1/(z + a)`` at Nyquist with ``1/(1 − a)``."""
    a, b, dt = 0.7, 0.3, 0.01
    first = hinfnorm(control.ss([[a]], [[b]], [[1.0]], [[0.0]], dt))
    assert first.norm == pytest.approx(b / (1 - a), rel=3e-9)
    assert first.peak_frequency_rad_s == pytest.approx(0.0, abs=1e-9)
    fir = hinfnorm(control.ss([[0.0]], [[1.0]], [[1.0]], [[1.0]], dt))
    assert fir.norm == pytest.approx(2.0, rel=3e-9)
    nyquist = hinfnorm(control.ss([[-a]], [[1.0]], [[1.0]], [[0.0]], dt))
    assert nyquist.norm == pytest.approx(1 / (1 - a), rel=3e-9)
    assert nyquist.peak_frequency_rad_s == pytest.approx(np.pi / dt, rel=3e-9)
    with pytest.raises(ValueError, match="discrete_method"):
        hinfnorm(control.ss([[a]], [[b]], [[1.0]], [[0.0]], dt), discrete_method="tustin")


@pytest.mark.parametrize(("order", "seed", "dt"), [(8, 14, 0.01), (5, 2, 0.5), (11, 7, 0.001)])
def test_discrete_pencil_and_bilinear_iterations_agree(order: int, seed: int, dt: float) -> None:
    """Two algorithms (discrete pencil, continuous Hamiltonian of the bilinear image) and a
    dense sweep around the peak; (8, 14, 0.01) has a pair at |z| = 0.99984 that a unit-circle
    tolerance of 1e-8 on the pencil missed by 9e-5."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((order, order))
    A -= (np.linalg.eigvals(A).real.max() + 0.05) * np.eye(order)
    sys = control.c2d(control.ss(A, rng.standard_normal((order, 2)),
                                 rng.standard_normal((3, order)), np.zeros((3, 2))), dt)  # fmt: skip
    pencil = hinfnorm(sys)
    bilinear = hinfnorm(sys, discrete_method="bilinear")
    assert pencil.norm == pytest.approx(bilinear.norm, rel=1e-8)
    w = pencil.peak_frequency_rad_s
    sweep = sigma(sys, np.linspace(max(w - 1e-3 / dt, 0.0), w + 1e-3 / dt, 4001))[:, 0].max()
    assert sweep <= pencil.norm * (1 + 1e-9)
    assert sweep == pytest.approx(pencil.norm, rel=1e-6)


def test_peak_just_above_the_feedthrough_is_found() -> None:
    """``(s² − 1.1s)/(s² + 1.9s + 2.2)`` rolls towards ``|D| = 1`` from above: the reduced
    Hamiltonian at the first level ``1 + 2e-9`` had entries ~1e8 and returned 1.000000001 at
    ω = ∞. Peer: ``|G(jω)|² = (ω⁴ + 1.21ω²)/((2.2 − ω²)² + 3.61ω²)`` maximised by a dense sweep
    (and SLICOT AB13DD, 1.0956485236671722 at 2.32033 rad/s)."""
    G = control.ss(control.tf([1.0, -1.1, 0.0], [1.0, 1.9, 2.2]))
    result = hinfnorm(G)
    w = np.linspace(2.2, 2.45, 200001)
    closed_form = np.sqrt((w**4 + 1.21 * w**2) / ((2.2 - w**2) ** 2 + 3.61 * w**2)).max()
    assert closed_form <= result.norm <= closed_form * (1 + 3e-9)  # accuracy [γ, γ(1 + 2e-9)]
    assert result.norm == pytest.approx(control.linfnorm(G)[0], rel=1e-8)
    assert result.peak_frequency_rad_s == pytest.approx(2.32033, rel=1e-4)


def _lightly_damped(seed: int) -> control.StateSpace:
    """Pairs with ζ ∈ [1e-3, 0.1], ω_n ∈ [0.1, 100] rad/s, real poles, a random D of scale 0.1–10."""
    rng = np.random.default_rng(seed)
    blocks = []
    for _ in range(int(rng.integers(1, 4))):
        wn, zeta = 10 ** rng.uniform(-1, 2), 10 ** rng.uniform(-3, -1)
        wd = wn * np.sqrt(1 - zeta**2)
        blocks.append(np.array([[-zeta * wn, wd], [-wd, -zeta * wn]]))
    blocks += [np.array([[-(10 ** rng.uniform(-1, 2))]]) for _ in range(int(rng.integers(0, 3)))]
    A0 = scipy.linalg.block_diag(*blocks)
    n = A0.shape[0]
    T = rng.standard_normal((n, n)) + 2 * np.eye(n)
    m, p = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    D = rng.standard_normal((p, m)) * 10 ** rng.uniform(-1, 1)
    return control.ss(T @ A0 @ np.linalg.inv(T), rng.standard_normal((n, m)),
                      rng.standard_normal((p, n)), D)  # fmt: skip


def _biproper_tf(seed: int) -> control.StateSpace:
    """Random stable ``n(s)/d(s)`` of equal degree 2–6: σ̄ often tends to |D| from above."""
    rng = np.random.default_rng(20_000 + seed)
    k = int(rng.integers(1, 4))
    roots = -(10 ** rng.uniform(-1, 1, k)) + 1j * rng.uniform(0, 3, k)
    den = np.real(np.poly(np.concatenate([roots, roots.conj()])))
    return control.ss(control.tf(rng.standard_normal(den.size), den))


def _peer_lower_bound(G: control.StateSpace, w_peak: float) -> float:
    """max(SLICOT AB13DD, a 20 000-point log sweep, a dense sweep around SLICOT's peak)."""
    ref, w_ref = control.linfnorm(G)
    grids = [np.concatenate([[0.0], np.logspace(-3, 4, 20000)])]
    if np.isfinite(w_ref) and w_ref > 0:
        grids.append(np.linspace(0.99 * w_ref, 1.01 * w_ref, 4001))
    return max(float(ref), *(float(sigma(G, g)[:, 0].max()) for g in grids))


@pytest.mark.parametrize("family", [_lightly_damped, _biproper_tf])
def test_random_systems_with_feedthrough_against_slicot_and_a_sweep(family) -> None:
    """60 seeded systems per family, ``D ≠ 0``: never below the peer lower bound, and every norm
    is σ̄ evaluated at the returned frequency (so never above the true norm by more than 1e-9).
    The reduced Hamiltonian this replaced fell short on seeds 8, 17, 27, 49 of the biproper
    family (by up to 9.3 %); SLICOT itself falls short on seeds 8 and 39 (by up to 14 %)."""
    slicot_short = 0
    for seed in range(60):
        G = family(seed)
        if not is_stable(G):
            continue
        result = hinfnorm(G)
        assert result.norm >= _peer_lower_bound(G, result.peak_frequency_rad_s) * (1 - 1e-9)
        w = result.peak_frequency_rad_s
        attained = sigma(G, [w])[0, 0] if np.isfinite(w) else np.linalg.svd(G.D)[1][0]
        assert result.norm == pytest.approx(attained, rel=3e-9)
        slicot_short += control.linfnorm(G)[0] < result.norm * (1 - 1e-6)
    assert slicot_short <= 2


@pytest.mark.parametrize("seed", range(6))
def test_discrete_pencil_and_bilinear_agree_with_feedthrough(seed: int) -> None:
    """D ≠ 0 (the module doc's 7e-10 claim), and the Tustin image of a lightly damped system has
    the continuous norm (the bilinear map preserves it)."""
    rng = np.random.default_rng(seed)
    order = 2 + 2 * seed
    A = rng.standard_normal((order, order))
    A -= (np.linalg.eigvals(A).real.max() + 0.05) * np.eye(order)
    sysd = control.c2d(control.ss(A, rng.standard_normal((order, 2)),
                                  rng.standard_normal((3, order)), rng.standard_normal((3, 2))),
                       [0.001, 0.01, 0.1, 0.5][seed % 4])  # fmt: skip
    assert hinfnorm(sysd).norm == pytest.approx(
        hinfnorm(sysd, discrete_method="bilinear").norm, rel=2e-9
    )
    G = _lightly_damped(seed)
    for dt in (0.01, 0.2):
        assert hinfnorm(control.c2d(G, dt, "tustin")).norm == pytest.approx(
            hinfnorm(G).norm, rel=1e-6
        )
