"""Friction feedforward (TORA-paper band and factor) and the adaptive Stribeck estimate."""

from __future__ import annotations

import numpy as np
import pytest

from mpc.adaptive import AdaptiveFrictionEstimator
from mpc.errors import InvalidParameter, NonFiniteInput
from mpc.friction_ff import Dither, FrictionFeedforward
from plants.friction import CoulombFriction, StribeckFriction, stribeck_regressor


def test_tora_band_and_undercompensation() -> None:
    """TORA paper: 90 % of the identified force, scaled to zero below |ė| = 0.035 m/s."""
    ff = FrictionFeedforward(CoulombFriction(4.0), compensation=0.9, velocity_band=0.035)
    assert ff.force(0.2) == pytest.approx(0.9 * 4.0)
    assert ff.force(-0.2) == pytest.approx(-0.9 * 4.0)
    assert ff.force(0.0175) == pytest.approx(0.5 * 0.9 * 4.0)
    assert ff.force(0.035) == pytest.approx(0.9 * 4.0)
    assert ff.force(0.0) == 0.0


def test_actuator_gain_dither_and_limit() -> None:
    ff = FrictionFeedforward(
        CoulombFriction(6.0),
        actuator_gain=12.0,  # N/V
        dither=Dither(amplitude=0.2, frequency_hz=50.0),
        limit=0.6,
    )
    assert ff.command(0.1, t=0.0) == pytest.approx(0.5)  # 6 N / 12 N/V
    assert ff.command(0.1, t=1.0 / 200.0) == pytest.approx(0.6)  # 0.5 + 0.2, clipped
    assert ff.command(-0.1, t=3.0 / 200.0) == pytest.approx(-0.6)


def test_any_callable_and_stribeck_model() -> None:
    model = StribeckFriction(f_s=5.0, f_c=3.0, f_v=2.0, v_s=0.01, delta=2.0)
    ff = FrictionFeedforward(model)
    for v in (-0.3, -0.005, 0.002, 0.5):
        assert ff.force(v) == pytest.approx(-float(model.force(v)))
    ff_callable = FrictionFeedforward(lambda v: -2.0 * v)
    assert ff_callable.force(0.5) == pytest.approx(1.0)


def test_feedforward_bad_input() -> None:
    with pytest.raises(InvalidParameter, match="compensation"):
        FrictionFeedforward(CoulombFriction(1.0), compensation=2.0)
    with pytest.raises(InvalidParameter, match="friction"):
        FrictionFeedforward(3.0)
    with pytest.raises(NonFiniteInput):
        FrictionFeedforward(CoulombFriction(1.0)).command(float("nan"))


def test_adaptive_law_one_step_and_projection() -> None:
    gain = np.diag([0.1, 0.1, 0.2])
    est = AdaptiveFrictionEstimator(0.02, 2.0, gain=gain, initial=[1.0, 0.5, 0.0])
    v, r, dt = 0.01, 0.7, 0.01
    expected = np.array([1.0, 0.5, 0.0]) + dt * gain @ stribeck_regressor(v, 0.02, 2.0) * r
    est.update(0.0, v=v, r=r, dt=dt)
    np.testing.assert_allclose(est.parameters, expected, rtol=1e-14)
    # A large negative r cannot push the estimates below 0.
    est.update(0.01, v=v, r=-1e6, dt=dt)
    assert np.all(est.parameters >= 0.0)
    hist = est.history()
    assert hist.P.shape == (2, 3) and hist.t.tolist() == [0.0, 0.01]


def test_adaptive_estimate_cancels_friction_in_velocity_tracking() -> None:
    """1-DOF mass with Stribeck friction, velocity tracking with adaptive compensation.

    m v̇ = u + F(v), u = m v̇_ref + k r − F̂(v), r = v_ref − v, so m ṙ = −k r − S(v)ᵀ(P̂ − P)
    and V = m r²/2 + P̃ᵀΓ⁻¹P̃/2 decreases. Checked: the tracking error shrinks and the learnt
    friction curve matches the true one at the speeds visited (|v| ∈ [0.05, 0.35] m/s). The
    individual (f_c, f_v) split converges slowly (nearly collinear regressors at these speeds),
    so it is not asserted.
    """
    truth = StribeckFriction(f_s=4.0, f_c=2.5, f_v=3.0, v_s=0.02, delta=2.0)
    est = AdaptiveFrictionEstimator(0.02, 2.0, gain=[300.0, 300.0, 300.0])
    m, k, dt = 2.0, 20.0, 2e-3
    v = 0.0
    errors = np.empty(10_000)
    for i in range(errors.size):
        t = i * dt
        v_ref = 0.3 * np.sin(1.5 * t) + 0.05 * np.sin(7.0 * t)
        a_ref = 0.45 * np.cos(1.5 * t) + 0.35 * np.cos(7.0 * t)
        r = v_ref - v
        est.update(t, v=v, r=r, dt=dt)
        u = m * a_ref + k * r - est.force(v)
        v += dt * (u + float(truth.force(v))) / m
        errors[i] = abs(r)
    assert np.mean(errors[-2000:]) < 0.5 * np.mean(errors[:2000])
    speeds = np.concatenate([np.linspace(-0.35, -0.05, 16), np.linspace(0.05, 0.35, 16)])
    learnt = np.array([est.force(s) for s in speeds])
    true = np.asarray(truth.force(speeds))
    assert np.mean(np.abs(learnt - true)) < 0.1 * np.mean(np.abs(true))
    assert len(est.history().t) == errors.size
