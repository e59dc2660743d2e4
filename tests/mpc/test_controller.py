"""MPCController: the Controller protocol, operating-point offsets, feedforward wiring."""

from __future__ import annotations

from typing import Any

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
from tests.solver_tolerances import tol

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


class _LinearLaw:
    """A deterministic stand-in for the MPC (``δu = −K x + g r − h·e``), so the adapter's own
    arithmetic can be compared to 1e-12 without a solver's tolerance in between."""

    def __init__(self, mpc: OnlineMPC) -> None:
        self.spec = mpc.spec
        self.sample_time, self.n_x, self.n_u, self.n_r = DT, 2, 1, 1
        self.target = mpc.target

    def step(self, x: object, reference: object | None = None, **kw: object) -> np.ndarray:
        e = np.zeros(2) if kw.get("affine") is None else np.asarray(kw["affine"])
        r = np.asarray(reference, dtype=float)
        return np.array(
            [
                -30.0 * float(np.asarray(x)[0])
                - 3.0 * float(np.asarray(x)[1])
                + 20.0 * float(r[0])
                - 50.0 * float(e[1])
            ]
        )

    def reset(self) -> None:
        pass


def _reference_step(
    ctrl: MPCController, mpc: Any, z_prior: np.ndarray, t: float, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The former ``MPCController.step`` with the textbook filter: (u, d̂, next a-priori ẑ)."""
    kf = ctrl.observer
    assert kf is not None and ctrl.feedforward is not None
    z = z_prior + kf.L @ (y - ctrl.y_op - kf.C_a @ z_prior)
    x_hat = z[: kf.n_x]
    d_hat = z[kf.n_x :].copy() if kf.estimate_disturbance else np.zeros(kf.n_d)
    r = np.asarray(ctrl._reference(t), dtype=float).reshape(-1) - ctrl.reference_op
    u_ff = np.zeros(1)
    u_ff[0] = ctrl.feedforward.command(float(x_hat[1] + ctrl.x_op[1]), t)
    lo, hi = mpc.spec.u_min, mpc.spec.u_max
    if kf.estimate_disturbance:
        du = mpc.step(x_hat, r, affine=kf.B_d @ d_hat + kf.B @ u_ff)
        applied = np.clip(du + u_ff, lo, hi)
        z_next = kf.A_a @ z + kf.B_a @ applied
    else:
        du = mpc.step(x_hat, r)
        applied = np.clip(du + u_ff, lo, hi)
        z_next = kf.A_a @ z + kf.B_a @ (applied - u_ff)
    return ctrl.u_op + applied, d_hat, z_next


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("estimate_disturbance", [True, False])
def test_step_equals_the_unfused_computation_on_a_recorded_loop(
    estimate_disturbance: bool, exact: bool
) -> None:
    """The allocation-free step gives the former step's commands on the same measurements."""

    def build() -> tuple[MPCController, Any]:
        mpc: Any = _LinearLaw(_mpc()) if exact else _mpc()
        kf = DisturbanceKalmanFilter(
            _mass_spring(),
            1e-8,
            [1e-6, 1e-6],
            disturbance_noise=1e-2,
            estimate_disturbance=estimate_disturbance,
        )
        ctrl = MPCController(
            mpc,
            observer=kf,
            # A velocity band keeps u_ff continuous: a sign at v = 0 would turn rounding
            # differences of v̂ into 3 N jumps.
            feedforward=FrictionFeedforward(CoulombFriction(1.5), velocity_band=0.05),
            velocity_state=1,
            reference=lambda t: [0.3 if t < 1.5 else -0.2],
            x_op=[1.0, 0.0],
            u_op=[8.0],
            y_op=[1.0, 0.0],
        )
        return ctrl, mpc

    ctrl, _ = build()
    friction = CoulombFriction(2.0)
    rng = np.random.default_rng(3)
    x = np.zeros(2)  # deviation from the operating point
    ys, us, ds = [], [], []
    for k in range(300):
        y = x + np.array([1.0, 0.0]) + rng.normal(0.0, 1e-3, 2)
        u = ctrl.step(k * DT, y)
        ys.append(y)
        us.append(u.copy())
        ds.append(ctrl.last_disturbance)
        for _ in range(10):
            force = float(u[0]) - 8.0 + float(friction.force(x[1]))
            x = x + (DT / 10) * (_A_C @ x + _B_C[:, 0] * force)
    ref_ctrl, ref_mpc = build()
    z = np.zeros(ref_ctrl.observer.n_augmented)  # type: ignore[union-attr]
    for k, y in enumerate(ys):
        u_ref, d_ref, z = _reference_step(ref_ctrl, ref_mpc, z, k * DT, y)
        # The filter's fused products round differently (1e-14); once in a while OSQP's
        # termination test flips on that and the commands differ at its tolerance.
        atol = 1e-12 if exact else tol("OSQP", "u_abs_rounding_flip")
        np.testing.assert_allclose(us[k], u_ref, rtol=0, atol=atol)
        np.testing.assert_allclose(ds[k], d_ref, rtol=0, atol=atol)
    assert np.ptp(np.asarray(us)) > 1.0  # the loop moved: the check is not of a constant
