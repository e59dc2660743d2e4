"""MACHA adaptive controller: both loops by hand, the adaptation law, convergence, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plants
from controllers import Controller, InvalidParameter
from controllers.macha_adaptive import (
    PAPER_BEAM_GAINS,
    PAPER_CART_GAINS,
    AdaptiveLoopGains,
    MachaAdaptive,
)
from controllers.reference import FilteredStep, ReferenceSample

REF = FilteredStep(start=1.1, target=1.9, time_constant_s=1.5)


def _stribeck(v: float, v_s: float, delta: float) -> np.ndarray:
    """S(v) of the MACHA paper, written out (independent of plants.friction)."""
    v = float(v)
    sgn = (v > 0) - (v < 0)
    ex = math.exp(-((abs(v) / v_s) ** delta))
    return np.array([ex * sgn, (1 - ex) * sgn, v])


@pytest.mark.parametrize("mode", ["measured", "reference"])
def test_one_sample_matches_hand_computation(mode: str) -> None:
    p = plants.MachaParams()
    P_c0, P_b0 = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 0.5])
    ctl = MachaAdaptive(
        REF,
        params=p,
        initial_cart_estimate=P_c0,
        initial_beam_estimate=P_b0,
        regressor_velocity=mode,
    )
    assert isinstance(ctl, Controller)
    t, (x, th, xd, thd) = 2.0, (1.5, -0.02, 0.05, 0.01)
    M5, g, d, h, J = 2.86, 9.81, 1.44, 0.10, 29.04
    r = REF(t)
    # Cart loop, eq. 25 (paper gains k1c = 2, kic = 0, k2c = 0.1, λ = 0.1).
    e, e_dot = x - r.position, xd - r.velocity
    rc = e_dot + 0.1 * e
    v_c = r.velocity - 0.1 * e if mode == "reference" else xd
    S_c = _stribeck(v_c, p.cart_vs_m_s, p.cart_delta)
    force = 2.0 * rc - M5 * (r.acceleration - 0.1 * e_dot) - S_c @ P_c0 + 0.1 * np.sign(rc)
    y_d = d * force / (M5 * g)
    # Beam loop, eq. 22 (k1b = 480, kib = 0, k2b = 2, λ = 10), y = d·sinθ.
    y, y_dot = d * math.sin(th), d * math.cos(th) * thd
    eb = y - y_d
    rb = y_dot + 10.0 * eb
    v_b = -10.0 * eb / (d * math.cos(th)) if mode == "reference" else thd
    S_b = _stribeck(v_b, p.beam_vs_rad_s, p.beam_delta)
    D22 = M5 * (x**2 + h**2) + J
    grav = g * (M5 * (x * math.cos(th) - h * math.sin(th)) + 18.0 * 0.72 * math.cos(th))
    tau = D22 / (d * math.cos(th)) * (-10.0 * y_dot) - 480.0 * rb + grav + S_b @ P_b0
    tau -= 2.0 * np.sign(rb)
    F2 = tau / (d * math.cos(th))
    assert float(ctl.step(t, [x, th, xd, thd])[0]) == pytest.approx(F2, rel=1e-12)
    assert ctl.last_height_reference_m == pytest.approx(y_d, rel=1e-12)
    # Adaptation, eq. 24 with the Lyapunov sign and projection onto P̂ ≥ 0.
    ts = 0.01
    np.testing.assert_allclose(
        ctl.cart_estimate,
        np.maximum(P_c0 - ts * np.array([0.1, 0.1, 0.1]) * S_c * rc, 0),
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        ctl.beam_estimate,
        np.maximum(P_b0 - ts * np.array([0.1, 0.1, 0.2]) * S_b * rb, 0),
        rtol=1e-12,
    )
    est = ctl.estimates
    assert est.t.tolist() == [t] and est.cart.shape == (1, 3)
    assert est.fs_estimate_final == ctl.cart_estimate[0] == ctl.fs_estimate_final


def test_paper_gains() -> None:
    assert (PAPER_BEAM_GAINS.k1, PAPER_BEAM_GAINS.ki, PAPER_BEAM_GAINS.k2) == (480, 0, 2)
    assert PAPER_BEAM_GAINS.lam == 10 and PAPER_BEAM_GAINS.Gamma == (0.1, 0.1, 0.2)
    assert (PAPER_CART_GAINS.k1, PAPER_CART_GAINS.ki, PAPER_CART_GAINS.k2) == (2, 0, 0.1)
    assert PAPER_CART_GAINS.lam == 0.1 and PAPER_CART_GAINS.Gamma == (0.1, 0.1, 0.1)


def test_cart_estimate_converges_on_a_rig_with_known_friction() -> None:
    """Cart loop on the cart row with a known Stribeck friction and an ideal beam.

    The rig: M5·ẍ = −M5·g·y_d/d − S(ẋ)ᵀP with P = (1.5 N, 1.0 N, 0.5 N·s/m) (the plant's
    defaults), the beam at y = y_d instantly. A sinusoidal reference keeps the cart moving and
    reversing, which excites f_s (low speed) and f_c; Γ = 10·I speeds the paper's 0.1·I up.
    f_v is barely excited at these speeds (0.15 m/s · 0.5 N·s/m = 0.07 N), so it is not checked.
    """
    p = plants.MachaParams()
    P = np.array([p.cart_fs_n, p.cart_fc_n, p.cart_fv_ns_per_m])
    A, w = 0.3, 0.5
    ref = lambda t: ReferenceSample(  # noqa: E731
        1.1 + A * math.sin(w * t), A * w * math.cos(w * t), -A * w * w * math.sin(w * t)
    )
    gains = AdaptiveLoopGains(k1=2.0, ki=0.0, k2=0.1, lam=0.1, Gamma=(10.0, 10.0, 10.0))
    ctl = MachaAdaptive(ref, params=p, cart_gains=gains, regressor_velocity="measured")
    x, v = 1.1, 0.0
    ts, n = 0.01, 10
    h = ts / n
    for k in range(6000):
        ctl.step(k * ts, [x, 0.0, v, 0.0])
        sin_th = ctl.last_height_reference_m / p.d_m
        for _ in range(n):
            friction = _stribeck(v, p.cart_vs_m_s, p.cart_delta) @ P
            x, v = x + h * v, v + h * (-p.gravity_m_s2 * sin_th - friction / p.cart_mass_kg)
    fs_hat, fc_hat, _ = ctl.cart_estimate
    assert fs_hat == pytest.approx(P[0], rel=0.10)
    assert fc_hat == pytest.approx(P[1], rel=0.15)
    history = ctl.estimates.cart[:, 0]
    assert history[0] < 0.1 * P[0]  # it started from no knowledge and learnt


def test_bad_arguments() -> None:
    with pytest.raises(InvalidParameter, match="Gamma"):
        AdaptiveLoopGains(k1=1.0, ki=0.0, k2=0.0, lam=1.0, Gamma=(0.1, 0.1))  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="k1"):
        AdaptiveLoopGains(k1=-1.0, ki=0.0, k2=0.0, lam=1.0)
    with pytest.raises(InvalidParameter, match="initial_cart_estimate"):
        MachaAdaptive(REF, initial_cart_estimate=[-1.0, 0.0, 0.0])
    with pytest.raises(InvalidParameter, match="regressor_velocity"):
        MachaAdaptive(REF, regressor_velocity="estimated")
    with pytest.raises(InvalidParameter, match="cart_gains"):
        MachaAdaptive(REF, cart_gains=(2.0, 0.0, 0.1, 0.1))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        MachaAdaptive(REF).step(0.0, [1.0])


def test_reset_restores_estimates_and_clears_history() -> None:
    ctl = MachaAdaptive(REF, initial_cart_estimate=[0.5, 0.5, 0.0])
    for k in range(5):
        ctl.step(0.01 * k, [1.1, 0.0, 0.01, 0.0])
    assert len(ctl.estimates.t) == 5
    ctl.reset()
    assert ctl.cart_estimate.tolist() == [0.5, 0.5, 0.0] and len(ctl.estimates.t) == 0


def test_history_can_be_bounded_for_long_rig_runs() -> None:
    from controllers.macha_adaptive import MachaAdaptive
    from controllers.reference import FilteredStep

    law = MachaAdaptive(FilteredStep(1.1, 1.9, 1.5), max_history=5)
    y = np.array([1.1, 0.0, 0.0, 0.0])
    for k in range(12):
        law.step(0.01 * k, y)
    est = law.estimates
    assert est.t.tolist() == pytest.approx([0.07, 0.08, 0.09, 0.10, 0.11])
    assert est.cart.shape == (5, 3)
