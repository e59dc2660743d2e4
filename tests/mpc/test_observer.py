"""Kalman filter with input-disturbance state: detectability, gains, offset-free control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from mpc import OnlineMPC
from mpc.errors import DimensionMismatch, InvalidParameter, NonFiniteInput, NotDetectable
from mpc.observer import DisturbanceKalmanFilter
from tests.mpc.models import cart_pendulum


def _filter(**kw: object) -> DisturbanceKalmanFilter:
    args: dict[str, object] = dict(
        process_noise=1e-8, measurement_noise=[1e-6, 1e-8, 1e-6], disturbance_noise=1e-2
    )
    args.update(kw)
    return DisturbanceKalmanFilter(cart_pendulum(), **args)  # type: ignore[arg-type]


def test_gain_solves_the_filter_riccati_equation() -> None:
    kf = _filter()
    A, C, P = kf.A_a, kf.C_a, kf.P_prior
    W = np.diag([1e-8] * 4 + [1e-2])
    V = np.diag([1e-6, 1e-8, 1e-6])
    # P = A P Aᵀ − A P Cᵀ (C P Cᵀ + V)⁻¹ C P Aᵀ + W (a-priori covariance)
    S = C @ P @ C.T + V
    residual = A @ P @ A.T - A @ P @ C.T @ np.linalg.solve(S, C @ P @ A.T) + W - P
    assert np.max(np.abs(residual)) <= 1e-9 * np.max(np.abs(P))
    assert np.max(np.abs(kf.error_dynamics_eigenvalues())) < 1.0


def test_not_detectable_when_only_velocity_is_measured() -> None:
    # Double integrator measuring only velocity: the position (λ = 1) is unobservable.
    sys = control.ss([[1.0, 0.1], [0.0, 1.0]], [[0.005], [0.1]], [[0.0, 1.0]], [[0.0]], 0.1)
    with pytest.raises(NotDetectable, match="augmented"):
        DisturbanceKalmanFilter(sys, 1e-6, 1e-4)
    with pytest.raises(NotDetectable, match=r"the model \(A, C\)"):
        DisturbanceKalmanFilter(sys, 1e-6, 1e-4, estimate_disturbance=False)


def test_input_disturbance_not_detectable_when_it_cancels_at_steady_state() -> None:
    # Stable plant whose only output is a velocity-like combination insensitive to d at DC:
    # y = x1 − x2 with x1, x2 driven identically → rank [[A − I, B], [C, 0]] < n + 1.
    sys = control.ss(np.diag([0.5, 0.5]), [[1.0], [1.0]], [[1.0, -1.0]], [[0.0]], 0.1)
    with pytest.raises(NotDetectable) as info:
        DisturbanceKalmanFilter(sys, 1e-6, 1e-4)
    np.testing.assert_allclose(np.abs(info.value.eigenvalues), [1.0])


def test_bad_arguments() -> None:
    with pytest.raises(DimensionMismatch, match="measurement_noise"):
        _filter(measurement_noise=[1.0, 1.0])
    with pytest.raises(InvalidParameter, match="positive definite"):
        _filter(measurement_noise=[1.0, 0.0, 1.0])
    kf = _filter()
    with pytest.raises(DimensionMismatch, match="y must have shape"):
        kf.correct(np.zeros(4))


def _closed_loop(estimate_disturbance: bool) -> tuple[np.ndarray, np.ndarray]:
    """Linear pendulum with a constant 1.5 N input disturbance, tracking x = 0.2 m."""
    sys = cart_pendulum()
    mpc = OnlineMPC(
        sys, 30, np.diag([10.0, 1.0, 10.0, 1.0]), 0.01, u_min=-20, u_max=20, tracked_outputs=[1]
    )
    kf = _filter(estimate_disturbance=estimate_disturbance)
    x = np.array([0.02, 0.0, 0.0, 0.0])
    d_true = 1.5
    d_hat = np.zeros(1)
    for _ in range(1500):
        est = kf.correct(sys.C @ x)
        u = mpc.step(est.x, [0.2], disturbance=est.d)
        kf.predict(u)
        x = sys.A @ x + sys.B @ (u + d_true)
        d_hat = est.d
    return x, d_hat


def test_offset_free_tracking_under_constant_input_disturbance() -> None:
    x, d_hat = _closed_loop(estimate_disturbance=True)
    assert x[2] == pytest.approx(0.2, abs=1e-5)  # no static cart error
    assert d_hat[0] == pytest.approx(1.5, abs=1e-4)
    x_plain, _ = _closed_loop(estimate_disturbance=False)
    # Without the disturbance state the same loop keeps a visible offset.
    assert abs(x_plain[2] - 0.2) > 1e-2


def test_disturbance_on_an_unactuated_input_column() -> None:
    """A force on the second body (model input 1) estimated through B_d = B[:, 1]."""
    # Two masses: the force u acts on mass 1, the disturbance on mass 2; springs to ground.
    A_c = np.array([[0, 1, 0, 0], [-20, -1, 10, 0], [0, 0, 0, 1], [10, 0, -20, -1]], float)
    B_c = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], float)
    sys = control.c2d(control.ss(A_c, B_c, np.eye(4), np.zeros((4, 2))), 0.01)
    kf = DisturbanceKalmanFilter(
        sys, 1e-8, 1e-6, disturbance_noise=1e-2, control_inputs=[0], disturbance_inputs=[1]
    )
    np.testing.assert_allclose(kf.B_d, np.asarray(sys.B)[:, 1:])
    x = np.zeros(4)
    for _ in range(1500):
        est = kf.correct(x)
        kf.predict(np.array([0.5]))
        x = sys.A @ x + sys.B @ np.array([0.5, -2.0])
    assert est.d.shape == (1,)
    assert est.d[0] == pytest.approx(-2.0, abs=1e-3)


def _textbook_filter(kf: DisturbanceKalmanFilter, ys: np.ndarray, us: np.ndarray) -> np.ndarray:
    """The unfused updates ``ẑ + L (y − C_a ẑ)`` and ``A_a ẑ + B_a u`` (the former code)."""
    z_prior = np.zeros(kf.n_augmented)
    out = np.empty((len(ys), kf.n_augmented))
    for k, (y, u) in enumerate(zip(ys, us, strict=True)):
        z_post = z_prior + kf.L @ (y - kf.C_a @ z_prior)
        out[k] = z_post
        z_prior = kf.A_a @ z_post + kf.B_a @ u
    return out


@pytest.mark.parametrize("estimate_disturbance", [True, False])
def test_fused_updates_equal_the_textbook_filter_on_a_recorded_loop(
    estimate_disturbance: bool,
) -> None:
    # Record 400 samples of the pendulum MPC loop under a 0.3 V input disturbance with
    # measurement noise, then replay them through a fresh filter and the textbook formulas.
    kf = _filter(estimate_disturbance=estimate_disturbance)
    sys = cart_pendulum()
    mpc = OnlineMPC(
        sys, 10, np.diag([100.0, 1.0, 10.0, 1.0]), 0.1, u_min=-5, u_max=5, tracked_outputs=[1]
    )
    A, B, C = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    rng = np.random.default_rng(7)
    x = np.array([0.02, 0.0, 0.01, 0.0])
    ys, us = [], []
    for _ in range(400):
        y = C @ x + rng.normal(0.0, [1e-3, 1e-4, 1e-3])
        est = kf.correct(y)
        u = mpc.step(est.x, [0.0], disturbance=est.d)
        kf.predict(u)
        ys.append(y)
        us.append(u)
        x = A @ x + B[:, 0] * (u[0] + 0.3)
    ys_arr, us_arr = np.array(ys), np.array(us)
    expected = _textbook_filter(kf, ys_arr, us_arr)
    kf.reset()
    got = np.empty_like(expected)
    for k in range(len(ys_arr)):
        got[k] = kf.correct_in_place(ys_arr[k])
        kf.predict(us_arr[k])
    assert np.max(np.abs(got - expected)) <= 1e-12
    assert np.max(np.abs(expected)) > 1e-2  # the sequence really moved the estimate
    if estimate_disturbance:  # and the disturbance was learned
        assert abs(expected[-1, -1] - 0.3) < 0.05


def test_in_place_update_is_the_filters_buffer_and_checks_its_input() -> None:
    kf = _filter()
    z = kf.correct_in_place(np.array([0.01, 0.0, 0.0]))
    est = kf.estimate
    np.testing.assert_array_equal(z, np.concatenate([est.x, est.d]))
    kf.predict(np.array([0.5]))
    z2 = kf.correct_in_place(np.array([0.0, 0.0, 0.0]))
    assert z2 is z  # overwritten by the next update: no allocation per sample
    with pytest.raises(DimensionMismatch, match="y"):
        kf.correct_in_place(np.zeros(2))
    with pytest.raises(NonFiniteInput, match="y"):
        kf.correct_in_place(np.array([0.0, np.inf, 0.0]))
    with pytest.raises(NonFiniteInput, match="u"):
        kf.predict(np.array([np.nan]))
