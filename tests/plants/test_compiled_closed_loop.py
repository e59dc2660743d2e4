"""The compiled closed loop (linear law + pendulum physics in one kernel) equals the Python loop.

Reference: the same controller with its ``linear_law`` hidden (a wrapper exposing only the
Controller protocol), which :func:`plants.simulate` steps from Python with the compiled
physics (itself tested bit-equal to the pure-Python stepper in test_compiled_pendulum.py).
Noise-free runs must agree to 1e-12 with the same events. The noise is drawn from the run's
generator in the Python path's order, so a law that ignores the measurement gives bit-equal
measurements, and a closed loop agrees to rounding over a second.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

import plants
from controllers import LTIController
from controllers.errors import NonFiniteCommand
from controllers.state_feedback import StateFeedbackController, pendulum_lqr
from plants import _compiled_closed_loop, _compiled_pendulum

TOL = 1e-12

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the compiled closed loop is optional",
)


class Hidden:
    """A controller seen only through the protocol (no ``linear_law``): the Python loop."""

    def __init__(self, inner):
        self.inner = inner
        self.sample_time = inner.sample_time

    def reset(self):
        self.inner.reset()

    def step(self, t, y):
        return self.inner.step(t, y)

    def reset_batch(self, B):
        self.inner.reset_batch(B)

    def step_batch(self, t, Y):
        return self.inner.step_batch(t, Y)


def _assert_same(a, b, tol=TOL):
    assert a.meta["engine"] == "compiled closed loop"
    assert b.meta["engine"] == "compiled physics"
    for name in ("t", "x", "y", "u", "u_requested", "d"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=tol)
    ea, eb = a.events, b.events
    if isinstance(a, plants.BatchTrajectory):
        ea = [e for row in ea for e in row]
        eb = [e for row in eb for e in row]
    assert [(e.kind, e.joint) for e in ea] == [(e.kind, e.joint) for e in eb]
    for x, y in zip(ea, eb, strict=True):
        assert abs(x.t - y.t) <= tol and abs(x.position - y.position) <= tol


@pytest.fixture(scope="module")
def lqr():
    return pendulum_lqr(plants.CartPendulum()).controller


def test_state_feedback_law_matches_its_step(lqr):
    # The matrices reproduce step() on an arbitrary measurement sequence (first sample
    # included: no derivative kick).
    law = lqr.linear_law()
    rng = np.random.default_rng(1)
    ys = rng.normal(size=(50, 3))
    lqr.reset()
    xc = law.x_init + law.E @ (ys[0] - law.y_offset)
    for y in ys:
        dy = y - law.y_offset
        u = law.C @ xc + law.D @ dy + law.u_offset
        xc = law.A @ xc + law.B @ dy
        np.testing.assert_allclose(u, lqr.step(0.0, y), rtol=0, atol=1e-12)


def test_lqr_on_the_pendulum_equals_the_python_loop(lqr):
    rig = plants.CartPendulum()
    kw = {"x0": [0.05, 0.0, 0.0, 0.0], "disturbance": [0.5]}
    a = plants.simulate(rig, lqr, 3.0, **kw)
    b = plants.simulate(rig, Hidden(lqr), 3.0, **kw)
    assert len(a.events) > 0  # the friction acts: stick-slip events to compare
    _assert_same(a, b)


def test_dynamic_lti_controller_equals_the_python_loop(lqr):
    # A dynamic LTI controller (the LQR's own matrices, so it stabilises) with offsets.
    law = lqr.linear_law()
    K = control.ss(law.A, law.B, law.C, law.D, lqr.sample_time)
    ctrl = LTIController(K, u_offset=[0.1], y_offset=[0.0, 0.01, 0.0])
    rig = plants.CartPendulum()
    a = plants.simulate(rig, ctrl, 2.0, x0=[0.03, 0.0, 0.0, 0.0])
    b = plants.simulate(rig, Hidden(ctrl), 2.0, x0=[0.03, 0.0, 0.0, 0.0])
    _assert_same(a, b)


def test_noise_stream_is_the_python_one():
    # A law that ignores y: trajectories cannot diverge, measurements must be bit-equal.
    K = control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, 0.0]], 0.01)
    ctrl = LTIController(K, u_offset=[1.5])
    rig = plants.CartPendulum()
    kw = {"x0": [0.1, 0.0, 0.0, 0.0], "sensors": "default", "seed": 7}
    a = plants.simulate(rig, ctrl, 1.0, **kw)
    b = plants.simulate(rig, Hidden(ctrl), 1.0, **kw)
    assert a.meta["engine"] == "compiled closed loop"
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.x, b.x)


def test_noisy_closed_loop_agrees_to_rounding(lqr):
    rig = plants.CartPendulum()
    kw = {"x0": [0.05, 0.0, 0.0, 0.0], "sensors": "default", "seed": 3}
    a = plants.simulate(rig, lqr, 1.0, **kw)
    b = plants.simulate(rig, Hidden(lqr), 1.0, **kw)
    _assert_same(a, b, tol=1e-9)


def test_batch_with_per_trajectory_gains_and_params(lqr):
    rig = plants.CartPendulum()
    B = 6
    rng = np.random.default_rng(4)
    K = lqr.K[None] * rng.uniform(0.8, 1.2, size=(B, 1, 1))
    ctrl = StateFeedbackController(
        K, lqr.sample_time, state_names=rig.state_names, output_names=rig.output_names
    )
    params = [
        dataclasses.replace(rig.params, coulomb_force_n=f, breakaway_force_n=1.3 * f)
        for f in rng.uniform(1.0, 5.0, B)
    ]
    X0 = np.zeros((B, 4))
    X0[:, 0] = rng.uniform(-0.05, 0.05, B)
    kw = {"params_batch": params, "x0_batch": X0, "disturbance": [0.3]}
    a = plants.simulate_batch(rig, 1.0, controller=ctrl, **kw)
    b = plants.simulate_batch(rig, 1.0, controller=Hidden(ctrl), **kw)
    _assert_same(a, b)


def test_batch_event_overflow_is_rerun_serially(lqr, monkeypatch):
    # Force every trajectory past its parallel event slice: the serial re-run must give the
    # same result as the Python loop.
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", 11)
    rig = plants.CartPendulum()
    X0 = np.zeros((3, 4))
    X0[:, 0] = [0.05, -0.04, 0.02]
    a = plants.simulate_batch(rig, 2.0, controller=lqr, x0_batch=X0)
    b = plants.simulate_batch(rig, 2.0, controller=Hidden(lqr), x0_batch=X0)
    assert max(len(e) for e in a.events) > 1
    _assert_same(a, b)


def test_batch_of_lti_controllers_with_seeded_noise():
    K = control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, 0.0]], 0.01)
    ctrls = [LTIController(K, u_offset=[u]) for u in (0.5, 1.0, 2.0)]
    X0 = np.tile([0.1, 0.0, 0.0, 0.0], (3, 1))
    kw = {"x0_batch": X0, "sensors": "default", "seed": 11}
    a = plants.simulate_batch(plants.CartPendulum(), 0.5, controller=ctrls, **kw)
    b = plants.simulate_batch(
        plants.CartPendulum(), 0.5, controller=[Hidden(c) for c in ctrls], **kw
    )
    assert a.meta["engine"] == "compiled closed loop"
    np.testing.assert_array_equal(a.y, b.y)


def _overflowing_controller():
    # Finite matrices whose output overflows to inf on the first sample.
    K = control.ss([[0.0]], [[0.0, 0.0, 0.0]], [[0.0]], [[1e308, 1e308, 0.0]], 0.01)
    return LTIController(K)


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_non_finite_command_stops_the_kernel():
    rig = plants.CartPendulum()
    x0 = [0.5, 0.0, 0.5, 0.0]  # both measured terms positive: 1e308 * 0.5 * 2 overflows
    with pytest.raises(NonFiniteCommand) as caught:
        plants.simulate(rig, _overflowing_controller(), 1.0, x0=x0)
    assert not np.all(np.isfinite(caught.value.command))
    with pytest.raises(NonFiniteCommand):
        plants.simulate(rig, Hidden(_overflowing_controller()), 1.0, x0=x0)
    X0 = np.array([[0.0, 0.0, 0.0, 0.0], x0])  # only the second trajectory overflows
    with pytest.raises(NonFiniteCommand):
        plants.simulate_batch(rig, 1.0, controller=[_overflowing_controller()] * 2, x0_batch=X0)


def test_subclass_that_changes_step_keeps_the_python_loop():
    class Doubled(LTIController):
        def step(self, t, y):
            return 2.0 * super().step(t, y)

    K = control.ss([[0.5]], [[1.0, 0.0, 0.0]], [[1.0]], [[0.0, 0.0, 0.0]], 0.01)
    assert LTIController(K).linear_law() is not None
    assert Doubled(K).linear_law() is None
    traj = plants.simulate(plants.CartPendulum(), Doubled(K), 0.1)
    assert traj.meta["engine"] == "compiled physics"


def test_compiled_false_and_callable_disturbance_keep_the_python_loop(lqr):
    rig = plants.CartPendulum()
    ref = plants.simulate(rig, lqr, 0.1, compiled=False)
    assert ref.meta["engine"] == "reference"
    traj = plants.simulate(rig, lqr, 0.1, disturbance=lambda t, x: [0.0])
    assert traj.meta["engine"] == "compiled physics"


def _small_batch():
    from controllers.state_feedback import pendulum_lqr as lqr_design

    X0 = np.zeros((4, 4))
    X0[:, 0] = [0.01, 0.02, 0.03, 0.04]
    rig = plants.CartPendulum()
    return plants.simulate_batch(rig, 0.2, controller=lqr_design(rig).controller, x0_batch=X0).x


def test_a_process_that_ran_a_parallel_batch_can_fork_workers():
    # GNU OpenMP aborts a forked child of a process that used it; the kernels ask numba for a
    # fork-safe threading layer, so a study's process pool works after an in-process batch.
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    here = _small_batch()
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        there = pool.submit(_small_batch).result(timeout=120)
    np.testing.assert_array_equal(here, there)


def _full_suite(quantised=True):
    q = (1e-4, 1e-5, 0.0) if quantised else (0.0, 0.0, 0.0)
    return plants.SensorSuite(
        (
            plants.SensorChannel(1e-3, q[0], gain=1.01, offset=2e-4),
            plants.SensorChannel(1e-4, q[1], gain=0.99, offset=-1e-4),
            plants.SensorChannel(5e-3, q[2], gain=1.02, offset=3e-3),
        )
    )


def test_every_sensor_term_is_the_python_one():
    # Gain, offset, noise and quantisation on every channel, under a law that ignores y:
    # the measurements must be bit-equal.
    K = control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, 0.0]], 0.01)
    ctrl = LTIController(K, u_offset=[-2.0])
    kw = {"x0": [0.1, 0.0, 0.0, 0.0], "sensors": _full_suite(), "seed": 2}
    a = plants.simulate(plants.CartPendulum(), ctrl, 0.5, **kw)
    b = plants.simulate(plants.CartPendulum(), Hidden(ctrl), 0.5, **kw)
    assert a.meta["engine"] == "compiled closed loop"
    np.testing.assert_array_equal(a.y, b.y)


def test_saturation_matches_the_python_loop(lqr):
    # A start far enough out that the command saturates, through gains, offsets and noise
    # (no quantisation: a reading on a quantum boundary would flip on a rounding difference
    # and the trajectories part by K q, which is no test of the kernel).
    rig = plants.CartPendulum()
    kw = {"x0": [0.12, 0.0, 0.0, 0.0], "sensors": _full_suite(quantised=False), "seed": 2}
    a = plants.simulate(rig, lqr, 0.5, **kw)
    b = plants.simulate(rig, Hidden(lqr), 0.5, **kw)
    assert np.any(a.u_requested != a.u)  # saturated at some sample
    assert np.abs(a.u).max() == rig.input_limits[1][0]
    _assert_same(a, b, tol=1e-9)


def test_parallel_lock_is_fresh_in_a_forked_child():
    # A child forked while another thread holds the launch lock must not inherit it locked.
    import os
    import threading

    from plants import _compiled_closed_loop as ccl

    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    held, release = threading.Event(), threading.Event()

    def hold():
        with ccl._PARALLEL_LOCK:
            held.set()
            release.wait(10)

    th = threading.Thread(target=hold)
    th.start()
    held.wait(10)
    try:
        pid = os.fork()
        if pid == 0:  # child: the lock must be free
            os._exit(0 if ccl._PARALLEL_LOCK.acquire(timeout=5) else 1)
        _, code = os.waitpid(pid, 0)
    finally:
        release.set()
        th.join()
    assert os.waitstatus_to_exitcode(code) == 0


def test_threading_layer_warning_names_the_layer(monkeypatch, caplog):
    import numba

    from plants import _compiled_closed_loop as ccl

    monkeypatch.setattr(ccl, "_layer_checked", False)
    monkeypatch.setattr(numba, "threading_layer", lambda: "omp")
    with caplog.at_level("WARNING", logger="plants._compiled_closed_loop"):
        ccl._check_threading_layer()
        ccl._check_threading_layer()  # once only
    assert [r.getMessage().count("'omp'") for r in caplog.records] == [1]
