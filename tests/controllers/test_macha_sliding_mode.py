"""MACHA sliding mode: the law against hand computation and against the plant's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plants
from controllers import Controller, InvalidParameter
from controllers.macha_sliding_mode import MachaSlidingMode, SlidingModeGains, VariableRho
from controllers.reference import FilteredStep, ReferenceSample

REF = FilteredStep(start=1.1, target=1.9, time_constant_s=1.5)


def test_first_sample_matches_hand_computation() -> None:
    """Paper gains, Table 1 model, y = (1.3, −0.05, 0.2, 0.1) at t = 1 s, by hand."""
    p = plants.MachaParams()
    smc = MachaSlidingMode(REF, params=p)
    assert isinstance(smc, Controller)
    x, th, xd, thd = 1.3, -0.05, 0.2, 0.1
    r = REF(1.0)
    eps, eps_dot = r.position - x, r.velocity - xd
    s = eps_dot + 10.0 * eps
    a_r = r.acceleration + 0.1 * eps_dot + 5.0 * eps + 0.52 * s / (abs(s) + 0.5)
    M5, h, g, J = 2.86, 0.10, 9.81, 29.04
    theta_r = math.asin((-M5 * a_r - p.cart_fv_ns_per_m * xd) / (M5 * g))
    Fp = -M5 * x * thd**2 + M5 * g * math.sin(th) + p.cart_fv_ns_per_m * xd
    Fa = (
        2 * M5 * x * xd * thd
        + M5 * g * (x * math.cos(th) - h * math.sin(th))
        + 18.0 * g * 0.72 * math.cos(th)
        + p.beam_fv_nms_per_rad * thd
    )
    # First sample: no θ̇_r yet. Beam loop ω_b = √(g/h) (the printed law's), ζ = 0.3.
    wb = math.sqrt(g / h)
    theta_ddot = wb**2 * (theta_r - th) + 2 * 0.3 * wb * (0.0 - thd)
    tau = Fa + h * Fp + (M5 * x**2 + J) * theta_ddot
    F2 = tau / (1.44 * math.cos(th))
    assert float(smc.step(1.0, [x, th, xd, thd])[0]) == pytest.approx(F2, rel=1e-12)
    terms = smc.last_terms
    assert terms is not None and terms.theta_r == pytest.approx(theta_r, rel=1e-12)
    assert terms.dW == pytest.approx(0.52 * s / (abs(s) + 0.5), rel=1e-12)


def test_beam_row_inversion_is_exact_on_the_plant() -> None:
    """The plant's θ̈ under the law equals the commanded ω_b²(θ_r − θ) + 2ζω_b(θ̇_r − θ̇).

    This checks the elimination of ẍ (beam row (M5x² + J)θ̈ = τ_a − F_a − h·F_p) against the
    plant's full D, C, g model: the two are written independently.
    """
    # Viscous friction in both the law and the plant; no dry friction (the law neglects it);
    # a force limit that does not bind, so the structure is checked, not the saturation.
    p = plants.MachaParams(
        cart_fs_n=0.0, cart_fc_n=0.0, beam_fs_nm=0.0, beam_fc_nm=0.0, force_limit_n=1e5
    )
    rig = plants.Macha(p)
    smc = MachaSlidingMode(REF, params=p, beam_bandwidth_rad_s=12.0)
    for y in ([1.65, -0.02, 0.1, 0.05], [1.75, 0.03, -0.1, -0.1], [1.8, 0.0, 0.0, 0.0]):
        smc.reset()
        F2 = smc.step(2.0, y)
        terms = smc.last_terms
        assert terms is not None and abs(F2[0]) < p.force_limit_n
        expected = 12.0**2 * (terms.theta_r - y[1]) + 2 * 0.3 * 12.0 * (0.0 - y[3])
        xdot = rig.dynamics(0.0, y, F2)
        assert xdot[3] == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_settled_beam_gives_the_cart_the_commanded_acceleration() -> None:
    """With the beam at θ_r and at rest, the plant's ẍ equals W + ΔW (the cascade's intent)."""
    p = plants.MachaParams(cart_fs_n=0.0, cart_fc_n=0.0, beam_fs_nm=0.0, beam_fc_nm=0.0)
    smc = MachaSlidingMode(REF, params=p)
    x, xd = 1.4, 0.15
    terms_probe = MachaSlidingMode(REF, params=p)
    terms_probe.step(3.0, [x, 0.0, xd, 0.0])
    theta_r = terms_probe.last_terms.theta_r  # type: ignore[union-attr]
    # θ_r depends on (x, ẋ, t) only, so the state (x, θ_r, ẋ, 0) is consistent with it.
    F2 = smc.step(3.0, [x, theta_r, xd, 0.0])
    terms = smc.last_terms
    assert terms is not None
    xdot = plants.Macha(p).dynamics(0.0, [x, theta_r, xd, 0.0], F2)
    assert xdot[3] == pytest.approx(0.0, abs=1e-9)
    assert xdot[2] == pytest.approx(terms.W + terms.dW, rel=1e-9)


def test_variable_rho_law_and_clipping() -> None:
    vr = VariableRho()
    assert vr(0.0, 0.0, 0.0) == 0.78
    # 0.78 − (6.5·0.01 + 26·0.0025 + 26·0.0004) = 0.78 − 0.1404
    assert vr(0.01, 0.05, 0.02) == pytest.approx(0.6396, abs=1e-12)
    assert vr(1.0, 1.0, 1.0) == 0.26
    smc = MachaSlidingMode(REF, variable_rho=vr)
    assert smc.rho(0.1, 0.0, 0.05, 0.02) == pytest.approx(vr(0.01, 0.05, 0.02))


@pytest.mark.parametrize("fs", [0.127, 0.558, 1.5])
def test_dead_band_balances_the_break_away_force(fs: float) -> None:
    smc = MachaSlidingMode(REF)
    eps = smc.dead_band_m(fs)
    force = 2.86 * (5.0 * eps + 0.52 * 10.0 * eps / (10.0 * eps + 0.5))
    assert force == pytest.approx(fs, rel=1e-9)
    assert MachaSlidingMode(REF, variable_rho=VariableRho()).dead_band_m(fs) < eps


def test_beam_stiction_widens_the_dead_band_by_its_angle_offset() -> None:
    smc = MachaSlidingMode(REF)
    # τ_s = 8 N·m at x = 1.9 m: Δθ = 8/((2.86·1.9² + 29.04)·g/h) rad, force M5·g·sin Δθ.
    dtheta = 8.0 / ((2.86 * 1.9**2 + 29.04) * 9.81 / 0.10)
    widened = smc.dead_band_m(0.5, beam_breakaway_nm=8.0, x_m=1.9)
    assert widened == pytest.approx(smc.dead_band_m(0.5 + 2.86 * 9.81 * math.sin(dtheta)))
    assert widened > smc.dead_band_m(0.5)


def test_dead_band_of_the_papers_numbers() -> None:
    # 3 mm (simulation) and 15 mm (experiment) static errors ⇔ break-away 0.127 N and 0.558 N.
    smc = MachaSlidingMode(REF)
    assert smc.dead_band_m(0.1270) == pytest.approx(0.003, abs=5e-5)
    assert smc.dead_band_m(0.5577) == pytest.approx(0.015, abs=5e-5)


def test_frictionless_step_reaches_the_target() -> None:
    rig = plants.Macha().frictionless()
    smc = MachaSlidingMode(REF, params=rig.params)
    traj = plants.simulate(rig, smc, 12.0, x0=[1.1, 0.0, 0.0, 0.0], dt=2e-3)
    assert abs(traj.x[-1, 0] - 1.9) < 1e-3
    assert np.max(np.abs(traj.x[:, 1])) == pytest.approx(0.17, rel=0.15)  # paper: 0.17 rad peak
    assert np.max(np.abs(traj.u_requested[:, 0])) <= 350.0


def test_bad_arguments() -> None:
    with pytest.raises(InvalidParameter, match=r"gains\.rho"):
        SlidingModeGains(rho=-0.5)
    with pytest.raises(InvalidParameter, match="reference"):
        MachaSlidingMode(1.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="params"):
        MachaSlidingMode(REF, params=plants.ToraParams())  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="rho_min"):
        VariableRho(rho_min=1.0)
    with pytest.raises(InvalidParameter, match="beam_bandwidth_rad_s"):
        MachaSlidingMode(REF, beam_bandwidth_rad_s=0.0)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        MachaSlidingMode(REF).step(0.0, [1.0, 0.0])
    nan_ref = lambda t: ReferenceSample(math.nan, 0.0, 0.0)  # noqa: E731
    with pytest.raises(InvalidParameter, match="finite F2"):
        MachaSlidingMode(nan_ref).step(0.0, [1.0, 0.0, 0.0, 0.0])


def test_printed_law_without_beam_damping_diverges() -> None:
    """ζ = 0 is the paper's printed law (stiffness g/h, no damping): it loses the cart."""
    rig = plants.Macha().frictionless()
    smc = MachaSlidingMode(REF, params=rig.params, beam_damping_ratio=0.0)
    assert smc.beam_bandwidth_rad_s == pytest.approx(math.sqrt(9.81 / 0.10))
    traj = plants.simulate(rig, smc, 10.0, x0=[1.1, 0.0, 0.0, 0.0], dt=2e-3)
    assert np.max(traj.x[:, 0]) > rig.params.beam_length_m  # off the end of the beam
