"""TORA output regulator: regulator equations, the paper's eigenvalues, hand-computed commands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import Controller, ExosystemAmplitudeTooLarge, InvalidParameter
from controllers.tora_low_level import ArmFrictionCompensation
from controllers.tora_regulator import (
    PAPER_K,
    PAPER_OMEGA_RAD_S,
    RegulatorMode,
    ToraLinearModel,
    ToraOutputRegulator,
    exosystem_rotation,
    regulator_feedforward,
    regulator_state,
)

# The paper's CAD estimates (Section IV-B) and the virtual spring (Section IV-B, k = 500 N/m).
M_BAR, ML, J, K_SPRING = 20.965, 1.2514, 0.5405, 500.0
OMEGA = 2.0 * math.pi


@pytest.mark.parametrize("amplitude_n", [15.0, 25.0, 45.0])
def test_regulator_equations_hold_along_the_exosystem(amplitude_n: float) -> None:
    """x = π(w), T_u = c(w) solves the TORA equations with e ≡ 0 (residual ≤ 1e-9)."""
    a = ML * OMEGA**2
    for t in np.linspace(0.0, 1.0, 201):
        w = np.array([amplitude_n * math.sin(OMEGA * t), amplitude_n * math.cos(OMEGA * t)])
        w_dot = np.array([OMEGA * w[1], -OMEGA * w[0]])
        pi = regulator_state(w, ml_kg_m=ML, omega_rad_s=OMEGA)
        c = regulator_feedforward(w, ml_kg_m=ML, J_kg_m2=J, omega_rad_s=OMEGA)
        root = math.sqrt(a * a - w[0] ** 2)
        # Chain rule by hand: dπ3/dt and dπ4/dt along ẇ.
        theta, theta_dot = pi[2], pi[3]
        dpi3_dt = -w_dot[0] / root
        dpi4_dt = -OMEGA * w[1] * w[0] / root**3 * w_dot[0] - OMEGA / root * w_dot[1]
        theta_ddot = dpi4_dt
        e, e_dot, e_ddot = pi[0], pi[1], 0.0
        cart = (
            M_BAR * e_ddot
            + ML * (theta_ddot * math.cos(theta) - theta_dot**2 * math.sin(theta))
            + K_SPRING * e
            - w[0]
        )
        arm = J * theta_ddot + ML * e_ddot * math.cos(theta) - c
        assert e == 0.0 and e_dot == 0.0
        assert abs(theta_dot - dpi3_dt) <= 1e-9
        assert abs(cart) <= 1e-9
        assert abs(arm) <= 1e-9


def test_closed_loop_eigenvalues_are_the_papers() -> None:
    # Printed in Section V-A for the CAD estimates: −1.0313 ± 5.8493i, −0.9121 ± 3.8901i.
    lin = ToraLinearModel.from_parameters(M_bar_kg=M_BAR, ml_kg_m=ML, J_kg_m2=J, k_n_m=K_SPRING)
    eig = lin.closed_loop_eigenvalues(PAPER_K)
    expected = np.sort_complex(
        np.array([-1.0313 + 5.8493j, -1.0313 - 5.8493j, -0.9121 + 3.8901j, -0.9121 - 3.8901j])
    )
    np.testing.assert_allclose(eig, expected, atol=1e-4)


def test_exosystem_rotation_is_exact_over_many_samples() -> None:
    ts = 0.001
    R = exosystem_rotation(OMEGA, ts)
    w = np.array([0.0, 25.0])
    for _ in range(10_000):
        w = R @ w
    t = 10_000 * ts
    np.testing.assert_allclose(
        w, [25.0 * math.sin(OMEGA * t), 25.0 * math.cos(OMEGA * t)], atol=1e-9
    )


def test_step_matches_hand_computation_and_switches_on() -> None:
    ts = 0.01
    reg = ToraOutputRegulator(w0=[0.0, 15.0], sample_time=ts, switch_on_time_s=0.05)
    assert isinstance(reg, Controller)
    x = np.array([0.002, -0.01, 0.05, 0.3])
    K = np.asarray(PAPER_K)
    for k in range(10):
        t = k * ts
        u = float(reg.step(t, x)[0])
        if t < 0.05:
            assert reg.mode is RegulatorMode.FEEDBACK_ONLY
            assert u == pytest.approx(float(K @ x), abs=1e-12)
        else:
            # By hand: w(t) = 15·(sin ωt, cos ωt), a = m·l·ω² with the tuned m·l, J.
            ml, j = 1.3389, 0.4270
            a = ml * PAPER_OMEGA_RAD_S**2
            w1 = 15.0 * math.sin(PAPER_OMEGA_RAD_S * t)
            w2 = 15.0 * math.cos(PAPER_OMEGA_RAD_S * t)
            pi = np.array(
                [0.0, 0.0, -math.asin(w1 / a), -PAPER_OMEGA_RAD_S * w2 / math.sqrt(a**2 - w1**2)]
            )
            c = j * PAPER_OMEGA_RAD_S**2 * w1 * (a**2 - w1**2 - w2**2) / (a**2 - w1**2) ** 1.5
            assert reg.mode is RegulatorMode.REGULATING
            assert u == pytest.approx(c + float(K @ (x - pi)), abs=1e-9)


def _simulate_ideal_tora(ts: float, switch_on: float, amplitude_n: float) -> np.ndarray:
    """e(t) of the frictionless TORA (eqs. 1) under the regulator with ZOH, RK4 at ts/2."""

    def f(x: np.ndarray, tu: float, fd: float) -> np.ndarray:
        e, e_dot, th, th_dot = x
        # The 2×2 mass matrix [[M̄, ml·cosθ], [ml·cosθ, J]] of eqs. (1), inverted by hand.
        mc = ML * math.cos(th)
        r_e, r_t = fd - K_SPRING * e + ML * th_dot**2 * math.sin(th), tu
        det = M_BAR * J - mc * mc
        e_ddot, th_ddot = (J * r_e - mc * r_t) / det, (M_BAR * r_t - mc * r_e) / det
        return np.array([e_dot, e_ddot, th_dot, th_ddot])

    def d(s: float) -> float:
        return amplitude_n * math.sin(OMEGA * s)

    reg = ToraOutputRegulator(
        w0=[0.0, amplitude_n], sample_time=ts, ml_kg_m=ML, J_kg_m2=J, switch_on_time_s=switch_on
    )
    x = np.zeros(4)
    es = []
    h = ts / 2
    for k in range(int(12.0 / ts)):
        tu = float(reg.step(k * ts, x)[0])
        for i in range(2):
            tt = k * ts + i * h
            k1 = f(x, tu, d(tt))
            k2 = f(x + h / 2 * k1, tu, d(tt + h / 2))
            k3 = f(x + h / 2 * k2, tu, d(tt + h / 2))
            k4 = f(x + h * k3, tu, d(tt + h))
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        es.append(x[0])
    return np.array(es)


def test_regulated_ideal_tora_converges_to_zero_displacement() -> None:
    """Frictionless model, exact estimates: e → 0 up to the zero-order-hold delay.

    The only mismatch left is the hold: the torque is c(w(t_k)) over [t_k, t_k + T_s), a delay of
    T_s/2, so the residual must scale with T_s (halve when T_s halves). Feedback alone leaves the
    forced oscillation.
    """
    tail_4ms = np.max(np.abs(_simulate_ideal_tora(0.004, 0.0, 15.0)[-500:]))
    tail_2ms = np.max(np.abs(_simulate_ideal_tora(0.002, 0.0, 15.0)[-1000:]))
    feedback = np.max(np.abs(_simulate_ideal_tora(0.004, math.inf, 15.0)[-500:]))
    assert tail_2ms < 7e-4
    assert tail_2ms / tail_4ms == pytest.approx(0.5, abs=0.08)
    assert feedback > 20 * tail_4ms


def test_bad_arguments_raise_clear_errors() -> None:
    with pytest.raises(InvalidParameter, match=r"K must be .*shape \(4,\)"):
        ToraOutputRegulator([29.0, -1.5, -11.0], w0=[0.0, 15.0], sample_time=0.001)
    with pytest.raises(InvalidParameter, match="sample_time"):
        ToraOutputRegulator(w0=[0.0, 15.0], sample_time=-1.0)
    with pytest.raises(ExosystemAmplitudeTooLarge, match="w0") as info:
        ToraOutputRegulator(w0=[0.0, 60.0], sample_time=0.001)  # m·l·ω² = 52.86 N
    assert info.value.limit_n == pytest.approx(1.3389 * OMEGA**2)
    with pytest.raises(ExosystemAmplitudeTooLarge):
        regulator_state([53.0, 0.0], ml_kg_m=1.3389, omega_rad_s=OMEGA)
    reg = ToraOutputRegulator(w0=[0.0, 15.0], sample_time=0.001)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        reg.step(0.0, [0.0, 0.0])


def test_arm_friction_compensation_scales_the_identified_torque() -> None:
    reg = ToraOutputRegulator(w0=[0.0, 15.0], sample_time=0.001, switch_on_time_s=math.inf)
    comp = ArmFrictionCompensation(reg, 0.8, 0.35, band_rad_s=0.02)
    assert isinstance(comp, Controller) and comp.sample_time == 0.001
    y = np.array([0.001, 0.0, 0.02, 0.01])  # inside the band: half the Coulomb level
    expected = float(np.asarray(PAPER_K) @ y) + 1.5 * (0.8 * 0.5 + 0.35 * 0.01)
    assert float(comp.step(0.0, y)[0]) == pytest.approx(expected, abs=1e-12)
    y_fast = np.array([0.0, 0.0, 0.0, -2.0])
    expected_fast = float(np.asarray(PAPER_K) @ y_fast) + 1.5 * (-0.8 - 0.7)
    assert float(comp.step(0.001, y_fast)[0]) == pytest.approx(expected_fast, abs=1e-12)
    with pytest.raises(InvalidParameter, match="coulomb_nm"):
        ArmFrictionCompensation(reg, -0.8, 0.35)
