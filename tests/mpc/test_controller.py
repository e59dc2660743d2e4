"""MPCController: the Controller protocol, operating-point offsets, feedforward wiring."""

from __future__ import annotations

import control
import numpy as np
import pytest

from controllers import Controller
from mpc import OnlineMPC
from mpc.controller import MPCController
from mpc.errors import InvalidParameter
from mpc.friction_ff import FrictionFeedforward
from mpc.observer import DisturbanceKalmanFilter
from plants.friction import CoulombFriction
from tests.mpc.models import cart_pendulum

DT = 0.01
# A mass on a spring with an offset equilibrium: states (position [m], velocity [m/s]).
_A_C = np.array([[0.0, 1.0], [-4.0, -0.4]])
_B_C = np.array([[0.0], [0.5]])


def _mass_spring() -> control.StateSpace:
    return control.c2d(control.ss(_A_C, _B_C, np.eye(2), np.zeros((2, 1))), DT)


def _mpc() -> OnlineMPC:
    return OnlineMPC(
        _mass_spring(), 20, np.diag([100.0, 1.0]), 0.01, u_min=-40, u_max=40, tracked_outputs=[0]
    )


def test_is_a_controller_and_applies_operating_point_offsets() -> None:
    ctrl = MPCController(
        _mpc(),
        output_matrix=np.eye(2),
        reference=1.3,
        reference_op=[1.0],
        x_op=[1.0, 0.0],
        u_op=[8.0],  # holds x = 1 m: 4·1 = 0.5·u
        y_op=[1.0, 0.0],
    )
    assert isinstance(ctrl, Controller)
    assert ctrl.sample_time == DT
    sys = _mass_spring()
    x = np.array([1.0, 0.0])  # absolute state at the operating point
    for k in range(600):
        u = ctrl.step(k * DT, x)
        x = sys.A @ (x - [1.0, 0.0]) + sys.B @ (u - 8.0) + [1.0, 0.0]
    assert x[0] == pytest.approx(1.3, abs=1e-6)
    # The absolute steady command: 4·1.3 / 0.5 = 10.4.
    assert float(u[0]) == pytest.approx(10.4, abs=1e-4)


def _friction_loop(feedforward: FrictionFeedforward | None) -> np.ndarray:
    """Mass–spring with Coulomb friction 2 N on the input, integrated at 1 ms."""
    ctrl = MPCController(
        _mpc(),
        output_matrix=np.eye(2),
        reference=lambda t: [0.3 if t < 2.0 else -0.2],
        feedforward=feedforward,
        velocity_state=1 if feedforward is not None else None,
    )
    friction = CoulombFriction(2.0)
    x = np.zeros(2)
    fine = 10
    xs = []
    for k in range(400):
        u = ctrl.step(k * DT, x)
        for _ in range(fine):
            force = float(u[0]) + float(friction.force(x[1]))
            x = x + (DT / fine) * (_A_C @ x + _B_C[:, 0] * force)
        xs.append(x.copy())
    return np.asarray(xs)


def test_feedforward_is_not_cancelled_by_the_mpc() -> None:
    """With an exact Coulomb feedforward the loop behaves like the friction-free one."""
    ideal = []
    ctrl = MPCController(
        _mpc(), output_matrix=np.eye(2), reference=lambda t: [0.3 if t < 2.0 else -0.2]
    )
    x = np.zeros(2)
    for k in range(400):
        u = ctrl.step(k * DT, x)
        for _ in range(10):
            x = x + (DT / 10) * (_A_C @ x + _B_C[:, 0] * float(u[0]))
        ideal.append(x.copy())
    with_ff = _friction_loop(FrictionFeedforward(CoulombFriction(2.0)))
    without = _friction_loop(None)
    err_ff = np.max(np.abs(with_ff[:, 0] - np.asarray(ideal)[:, 0]))
    err_plain = np.max(np.abs(without[:, 0] - np.asarray(ideal)[:, 0]))
    assert err_ff < 0.2 * err_plain


def test_observer_required_for_partial_measurements() -> None:
    mpc = OnlineMPC(cart_pendulum(), 10, np.eye(4), 1.0)
    with pytest.raises(InvalidParameter, match="output_matrix"):
        MPCController(mpc)
    kf = DisturbanceKalmanFilter(cart_pendulum(), 1e-8, [1e-6, 1e-6, 1e-6])
    ctrl = MPCController(mpc, observer=kf)
    u = ctrl.step(0.0, np.array([0.01, 0.0, 0.0]))
    assert u.shape == (1,) and np.isfinite(u).all()
    with pytest.raises(InvalidParameter, match="y"):
        ctrl.step(0.01, np.zeros(4))
    with pytest.raises(InvalidParameter, match="velocity_state"):
        MPCController(mpc, observer=kf, feedforward=FrictionFeedforward(CoulombFriction(1.0)))


def test_adaptive_friction_estimate_inside_the_controller() -> None:
    """The MACHA-style adaptive estimate as the feedforward's model learns the Coulomb level.

    Judged against the friction-free loop: the deviation that friction causes shrinks.
    """
    from mpc.adaptive import AdaptiveFrictionEstimator

    def loop(adaptive: AdaptiveFrictionEstimator | None, coulomb_n: float) -> np.ndarray:
        ff = FrictionFeedforward(adaptive) if adaptive is not None else None
        ctrl = MPCController(
            _mpc(),
            output_matrix=np.eye(2),
            reference=lambda t: [0.2 * np.sin(2.0 * t)],
            feedforward=ff,
            adaptive=adaptive,
            velocity_state=1 if adaptive is not None else None,
            error_weights=[5.0, 1.0] if adaptive is not None else None,
        )
        friction = CoulombFriction(coulomb_n)
        x, xs = np.zeros(2), []
        for k in range(800):
            u = ctrl.step(k * DT, x)
            for _ in range(10):
                force = float(u[0]) + float(friction.force(x[1]))
                x = x + (DT / 10) * (_A_C @ x + _B_C[:, 0] * force)
            xs.append(x[0])
        return np.asarray(xs)

    ideal = loop(None, 0.0)
    est = AdaptiveFrictionEstimator(0.01, 2.0, gain=[5.0, 5.0, 0.0])
    dev_adaptive = np.abs(loop(est, 2.0) - ideal)
    dev_plain = np.abs(loop(None, 2.0) - ideal)
    assert est.history().P.shape == (800, 3)
    assert 0.5 < est.parameters[0] + est.parameters[1] < 4.0  # towards the true 2 N
    assert np.mean(dev_adaptive[-300:]) < 0.5 * np.mean(dev_plain[-300:])
