"""Baselines: PID against hand computation, dither amplitude/frequency, Coulomb sign and band."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import Controller, NonFiniteCommand
from controllers.baselines import CoulombCompensation, Dither, PIDController
from controllers.law_errors import InvalidParameter


class _Constant:
    """A controller that always commands ``u0`` (the neutral inner law for wrapper tests)."""

    def __init__(self, u0: list[float], sample_time: float = 0.01) -> None:
        self.u0 = np.asarray(u0, dtype=float)
        self.sample_time = sample_time
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return self.u0.copy()


def test_pid_is_a_controller() -> None:
    assert isinstance(PIDController(1.0, sample_time=0.01), Controller)


def test_pid_step_response_matches_hand_computation() -> None:
    # e ≡ 1 (r = 1, y = 0): u_k = kp + ki·Ts·k (forward-Euler integral), no derivative (y const).
    kp, ki, kd, ts = 2.0, 3.0, 0.7, 0.01
    pid = PIDController(kp, ki, kd, sample_time=ts, reference=1.0, derivative_filter_time_s=0.05)
    u = [float(pid.step(k * ts, [0.0])[0]) for k in range(50)]
    expected = [kp + ki * ts * k for k in range(50)]
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-12)


def test_pid_filtered_derivative_of_a_ramp_matches_closed_form() -> None:
    # y_k = c·k·Ts → s_k − s_{k−1} = −c·Ts each sample after the first, so with
    # a = Tf/(Tf+Ts): D_k = −kd·c·(1 − a^k) (geometric sum of the backward-Euler filter).
    kd, ts, tf, c = 0.5, 0.01, 0.04, 2.0
    pid = PIDController(0.0, 0.0, kd, sample_time=ts, derivative_filter_time_s=tf)
    a = tf / (tf + ts)
    for k in range(40):
        u = float(pid.step(k * ts, [c * k * ts])[0])
        assert u == pytest.approx(-kd * c * (1.0 - a**k), abs=1e-12)


def test_pid_derivative_on_error_kicks_on_reference_step_measurement_does_not() -> None:
    ts = 0.01
    ref = lambda t: 0.0 if t < 0.05 else 1.0  # noqa: E731
    on_error = PIDController(0.0, 0.0, 0.1, sample_time=ts, reference=ref, derivative_on="error")
    on_meas = PIDController(0.0, 0.0, 0.1, sample_time=ts, reference=ref)
    kick = [float(on_error.step(k * ts, [0.0])[0]) for k in range(10)]
    none = [float(on_meas.step(k * ts, [0.0])[0]) for k in range(10)]
    # Unfiltered backward difference: kd·Δe/Ts = 0.1·1/0.01 = 10 at the step sample, then 0.
    assert kick[5] == pytest.approx(10.0) and kick[6] == pytest.approx(0.0)
    assert none == [0.0] * 10


def test_pid_anti_windup_does_not_integrate_while_saturated() -> None:
    ts = 0.1
    pid = PIDController(1.0, 1.0, sample_time=ts, reference=10.0, u_max=2.0, u_min=-2.0)
    for k in range(100):
        assert float(pid.step(k * ts, [0.0])[0]) == 2.0
    assert pid.integral == 0.0
    # Error reverses: the command leaves the limit at once, u = kp·e = −0.5 (no stored windup).
    pid.reference = 0.0
    assert float(pid.step(10.0, [0.5])[0]) == pytest.approx(-0.5)


def test_pid_without_limits_integrates_what_clamping_refuses() -> None:
    ts = 0.1
    pid = PIDController(1.0, 1.0, sample_time=ts, reference=10.0)
    for k in range(100):
        pid.step(k * ts, [0.0])
    assert pid.integral == pytest.approx(100 * ts * 10.0)
    pid.reset()
    assert pid.integral == 0.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"kp": math.nan, "sample_time": 0.01}, "kp"),
        ({"kp": 1.0, "sample_time": 0.0}, "sample_time"),
        ({"kp": 1.0, "sample_time": 0.01, "derivative_filter_time_s": -1.0}, "derivative_filter"),
        ({"kp": 1.0, "sample_time": 0.01, "n_outputs": 3, "output_index": 3}, "output_index"),
        ({"kp": 1.0, "sample_time": 0.01, "u_min": 1.0, "u_max": 1.0}, "u_min"),
        ({"kp": 1.0, "sample_time": 0.01, "derivative_on": "velocity"}, "derivative_on"),
    ],
)
def test_pid_bad_arguments_name_the_argument(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidParameter, match=name):
        PIDController(**kwargs)


def test_pid_rejects_wrong_measurement_shape() -> None:
    pid = PIDController(1.0, sample_time=0.01, n_outputs=3)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        pid.step(0.0, [0.0, 1.0])


@pytest.mark.parametrize("waveform", ["sine", "square", "triangle"])
def test_dither_amplitude_and_frequency(waveform: str) -> None:
    ts, amp, f_hz = 0.001, 0.3, 7.0
    dith = Dither(_Constant([1.0, -2.0], ts), amp, f_hz, waveform=waveform)
    t = np.arange(4000) * ts  # 4 s = 28 periods
    u = np.array([dith.step(tk, np.zeros(1)) for tk in t])
    for j, offset in enumerate([1.0, -2.0]):
        wave = u[:, j] - offset
        assert wave.max() == pytest.approx(amp, abs=1e-3)
        assert wave.min() == pytest.approx(-amp, abs=1e-3)
        # Frequency from the FFT peak (resolution 0.25 Hz at 4 s).
        spectrum = np.abs(np.fft.rfft(wave))
        f_peak = np.fft.rfftfreq(t.size, ts)[np.argmax(spectrum)]
        assert f_peak == pytest.approx(f_hz, abs=0.25)
        assert abs(wave.mean()) < 1e-2 * amp


def test_dither_per_input_amplitude_and_reset_delegates() -> None:
    inner = _Constant([0.0, 0.0])
    dith = Dither(inner, [1.0, 0.0], 25.0)  # quarter period at t = 0.01 s
    np.testing.assert_allclose(dith.step(0.01, np.zeros(1)), [1.0, 0.0], atol=1e-12)
    dith.reset()
    assert inner.resets == 1
    assert dith.sample_time == inner.sample_time


def test_dither_rejects_frequency_at_or_above_nyquist() -> None:
    with pytest.raises(InvalidParameter, match=r"frequency_hz.*Nyquist"):
        Dither(_Constant([0.0], 0.01), 1.0, 50.0)
    with pytest.raises(InvalidParameter, match="amplitude"):
        Dither(_Constant([0.0], 0.01), -1.0, 5.0)
    with pytest.raises(InvalidParameter, match="amplitude"):
        Dither(_Constant([0.0, 0.0], 0.01), [1.0, 2.0, 3.0], 5.0).step(0.0, np.zeros(1))


def test_coulomb_compensation_sign_band_and_units() -> None:
    # Amplifier with k_F = 20 N/V: 4 N of Coulomb friction is 0.2 V, added in the motion direction.
    comp = CoulombCompensation(
        _Constant([1.0]),
        4.0,
        velocity_index=2,
        n_outputs=3,
        band_m_s=0.01,
        input_per_newton=1 / 20.0,
    )
    cases = {0.5: 1.2, -0.5: 0.8, 0.01: 1.2, 0.005: 1.1, -0.0025: 0.95, 0.0: 1.0}
    for v, u_expected in cases.items():
        assert float(comp.step(0.0, [0.0, 0.0, v])[0]) == pytest.approx(u_expected, abs=1e-12)


def test_coulomb_compensation_without_band_is_pure_sign() -> None:
    comp = CoulombCompensation(
        _Constant([0.0, 0.0]), 2.0, velocity_index=0, n_outputs=1, input_index=1
    )
    np.testing.assert_array_equal(comp.step(0.0, [1e-9]), [0.0, 2.0])
    np.testing.assert_array_equal(comp.step(0.0, [-1e-9]), [0.0, -2.0])
    np.testing.assert_array_equal(comp.step(0.0, [0.0]), [0.0, 0.0])


def test_coulomb_compensation_bad_arguments() -> None:
    with pytest.raises(InvalidParameter, match="coulomb_force_n"):
        CoulombCompensation(_Constant([0.0]), -1.0, velocity_index=0, n_outputs=1)
    with pytest.raises(InvalidParameter, match="velocity_index"):
        CoulombCompensation(_Constant([0.0]), 1.0, velocity_index=3, n_outputs=3)
    comp = CoulombCompensation(_Constant([0.0]), 1.0, velocity_index=0, n_outputs=1, input_index=2)
    with pytest.raises(InvalidParameter, match="input_index"):
        comp.step(0.0, [0.1])


def test_wrappers_compose_into_a_controller() -> None:
    pid = PIDController(1.0, sample_time=0.01, n_outputs=2, reference=1.0)
    stack = CoulombCompensation(Dither(pid, 0.1, 10.0), 0.5, velocity_index=1, n_outputs=2)
    assert isinstance(stack, Controller)
    # t = 0.025 s is a quarter period of 10 Hz: 1·(1 − 0) + 0.1 + 0.5·sign(0.2).
    assert float(stack.step(0.025, [0.0, 0.2])[0]) == pytest.approx(1.6)


def test_wrappers_refuse_to_forward_a_non_finite_inner_command() -> None:
    bad = _Constant([math.nan])
    with pytest.raises(NonFiniteCommand):
        Dither(bad, 0.1, 5.0).step(0.0, np.zeros(1))
    with pytest.raises(NonFiniteCommand):
        CoulombCompensation(bad, 1.0, velocity_index=0, n_outputs=1).step(0.0, [0.1])
