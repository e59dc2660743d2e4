"""StateFeedbackController and the pendulum LQR: hand values, a Riccati cross-check, closed loop."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import plants
from controllers.law_errors import InvalidParameter
from controllers.state_feedback import LqrStatus, StateFeedbackController, pendulum_lqr


def test_full_state_law_hand_value():
    c = StateFeedbackController(
        [[1.0, 2.0], [0.0, -1.0]], 0.01, x_ref=[0.5, 0.0], u_ref=[1.0, -1.0]
    )
    # u = u_ref - K (x - x_ref) with x - x_ref = (0.5, 1): (1 - 2.5, -1 + 1)
    np.testing.assert_allclose(c.step(0.0, [1.0, 1.0]), [-1.5, 0.0])


def test_dirty_derivative_tracks_a_ramp_and_a_slow_sine():
    T, fc = 0.01, 10.0
    c = StateFeedbackController(
        [[0.0, -1.0]], T, state_names=("p", "p_dot"), output_names=("p",), derivative_filter_hz=fc
    )
    # u = +p_dot estimate. On a ramp of slope 0.3 the Tustin filter converges to 0.3.
    u = [c.step(k * T, [0.3 * k * T])[0] for k in range(200)]
    assert u[0] == 0.0  # no kick at start
    assert u[-1] == pytest.approx(0.3, rel=1e-9)
    # A 0.5 Hz sine, well below the 10 Hz corner: amplitude within 1 % of the true derivative.
    c.reset()
    w = 2 * np.pi * 0.5
    t = np.arange(600) * T
    est = np.array([c.step(tk, [np.sin(w * tk)])[0] for tk in t])
    assert np.abs(est[300:]).max() == pytest.approx(w, rel=1e-2)


def test_pendulum_lqr_matches_the_discrete_riccati_solution():
    rig = plants.CartPendulum()
    design = pendulum_lqr(rig, sample_time=0.01)
    assert design.status is LqrStatus.STABLE
    # Independent check with scipy: K = (R + B'PB)^-1 B'PA on the ZOH discretisation.
    sys = rig.linearize(np.zeros(4), [0.0])
    A, B = sys.A, sys.B[:, :1]
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 5))]]) * 0.01)
    Ad, Bd = M[:4, :4], M[:4, 4:]
    P = scipy.linalg.solve_discrete_are(Ad, Bd, design.Q, design.R)
    K = np.linalg.solve(design.R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    np.testing.assert_allclose(design.K, K, rtol=1e-8)
    np.testing.assert_allclose(
        np.sort(np.abs(design.closed_loop_poles)), np.sort(np.abs(np.linalg.eigvals(Ad - Bd @ K)))
    )


def test_lqr_stabilises_the_frictionless_pendulum_to_the_origin():
    rig = plants.CartPendulum()
    ctrl = pendulum_lqr(rig).controller
    traj = plants.simulate(rig, ctrl, 8.0, x0=[0.05, 0, 0, 0], friction=False)
    assert np.abs(traj.x[-1]).max() < 1e-3
    assert np.abs(traj.x[:, 0]).max() == pytest.approx(0.05)


def test_batch_step_equals_single_steps():
    ctrl = pendulum_lqr().controller
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(5, 3, 3)) * 0.01  # 5 samples, batch of 3
    ctrl.reset_batch(3)
    batch = [ctrl.step_batch(k * 0.01, Y[k]) for k in range(5)]
    for b in range(3):
        ctrl.reset()
        single = [ctrl.step(k * 0.01, Y[k, b]) for k in range(5)]
        np.testing.assert_allclose(np.array(batch)[:, b], np.array(single), rtol=1e-14)


def test_bad_input_is_named():
    with pytest.raises(InvalidParameter, match="x_ref must be shape"):
        StateFeedbackController([[1.0, 2.0]], 0.01, x_ref=[0.0])
    with pytest.raises(InvalidParameter, match="derivative_filter_hz"):
        StateFeedbackController([[1.0]], 0.01, derivative_filter_hz=80.0)
    with pytest.raises(InvalidParameter, match="state_names"):
        StateFeedbackController([[1.0, 1.0]], 0.01, state_names=("a", "b"), output_names=("a",))
    with pytest.raises(InvalidParameter, match="K must be finite"):
        StateFeedbackController([[np.nan]], 0.01)
    with pytest.raises(InvalidParameter, match="rig"):
        pendulum_lqr(plants.Tora())
