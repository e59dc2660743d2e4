"""The fast pendulum kernels: their trigonometry against libm, the lane batch against one-by-one.

- :func:`plants._fast_trig.sincos` / :func:`~plants._fast_trig.rotate` against ``math.sin`` /
  ``math.cos`` (libm, correctly rounded to within an ulp): a few ulp at most;
  :func:`~plants._fast_trig.fma` rounds once where the CPU has the instruction.
- The lane kernel of the closed-loop batch (:func:`plants._closed_loop_kernels.closed_loop_lanes`,
  blocks of vectorised lanes) must give each trajectory the bits it gets alone
  (:func:`plants.simulate`, the scalar kernel) and the bits of the serial batch kernel, events
  included — in a batch that exercises every branch: sliding, sticking, breaking away,
  reversals, a spinning rod (stage increments beyond the angle-addition bound), an angle beyond
  the fast reduction's range, a partial last block, sensor noise.
- The compiled physics' agreement with the pure-Python reference (1e-10, same events) is
  tested in test_compiled_pendulum.py; stick phases stay exactly at rest there too.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import plants
from controllers import LTIController
from controllers.state_feedback import pendulum_lqr
from plants import _compiled_closed_loop, _compiled_pendulum
from plants.events import EventKind

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the fast kernels are optional",
)


@pytest.fixture(scope="module")
def trig():
    from plants import _fast_trig

    return _fast_trig


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300))


def test_sincos_is_within_two_ulp_of_libm(trig):
    rng = np.random.default_rng(0)
    quarter = np.pi / 2 * np.arange(-8, 9)
    xs = np.concatenate(
        [
            rng.uniform(-4.0, 4.0, 3000),
            rng.uniform(-100.0, 100.0, 1000),
            rng.uniform(-trig.ANGLE_MAX, trig.ANGLE_MAX, 1000),
            quarter,
            np.nextafter(quarter, np.inf),
            np.nextafter(quarter, -np.inf),
            [0.0, 1e-300, -1e-12, 1e-8, np.pi, -np.pi],
        ]
    )
    got = np.array([trig.sincos(x) for x in xs])
    want_s = np.array([math.sin(x) for x in xs])
    want_c = np.array([math.cos(x) for x in xs])
    # Relative to the value, except where it is near zero (then relative to 1: the reduction
    # leaves an absolute error of about ulp(x) 2^-53 there).
    err_s = np.minimum(_ulps(got[:, 0], want_s), np.abs(got[:, 0] - want_s) / np.spacing(1.0))
    err_c = np.minimum(_ulps(got[:, 1], want_c), np.abs(got[:, 1] - want_c) / np.spacing(1.0))
    assert err_s.max() <= 2.0 and err_c.max() <= 2.0
    assert trig.sincos(0.0) == (0.0, 1.0)


def test_rotate_is_the_angle_addition_to_rounding(trig):
    rng = np.random.default_rng(1)
    a = rng.uniform(-4.0, 4.0, 2000)
    d = rng.uniform(-trig.DELTA_MAX, trig.DELTA_MAX, 2000)
    for ai, di in zip(a, d, strict=True):
        s, c = trig.rotate(math.sin(ai), math.cos(ai), di)
        # The peer rounds a + d first: its error is up to ulp(a + d) / 2 in the angle.
        slack = 2 * np.spacing(1.0) + np.spacing(abs(ai + di))
        assert abs(s - math.sin(ai + di)) <= slack
        assert abs(c - math.cos(ai + di)) <= slack


def _scenarios():
    """37 trajectories (one block of 37 of its 64 lanes: a count that is not a multiple of
    the 4-lane registers) covering every branch."""
    B = 37
    rng = np.random.default_rng(5)
    X0 = np.zeros((B, 4))
    X0[:, 0] = np.pi + rng.uniform(-0.3, 0.3, B)  # hanging, swinging
    X0[:, 3] = rng.uniform(-0.4, 0.4, B)  # cart launched: slides, then sticks or reverses
    X0[3] = [0.0, 80.0, 0.0, 0.2]  # spinning: stage increments beyond DELTA_MAX
    X0[4] = [2.0e5 + np.pi, 0.0, 0.0, 0.1]  # an angle beyond the fast reduction's range
    X0[5] = [np.pi, 0.0, 0.0, 0.0]  # at rest from the start
    offsets = rng.uniform(-1.5, 1.5, B)  # constant voltages: some below break-away
    gains = rng.uniform(-2.0, 2.0, B)  # a little feedback of the cart velocity
    ctrls = [
        LTIController(
            control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, g]], 0.01), u_offset=[u]
        )
        for g, u in zip(gains, offsets, strict=True)
    ]
    return X0, ctrls


def _same_bits(a, b):
    for name in ("x", "y", "u", "u_requested"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert len(a.events) == len(b.events)
    for ea, eb in zip(a.events, b.events, strict=True):
        assert [(e.t, e.kind, e.position, e.holding_force) for e in ea] == [
            (e.t, e.kind, e.position, e.holding_force) for e in eb
        ]


def test_lane_batch_gives_each_trajectory_its_own_bits():
    X0, ctrls = _scenarios()
    rig = plants.CartPendulum()
    batch = plants.simulate_batch(rig, 1.5, controller=ctrls, x0_batch=X0)
    assert batch.meta["engine"] == "compiled closed loop"
    kinds = {e.kind for row in batch.events for e in row}
    assert {EventKind.STICK, EventKind.SLIP, EventKind.REVERSAL} <= kinds
    for i in range(len(ctrls)):
        alone = plants.simulate(rig, ctrls[i], 1.5, x0=X0[i])
        assert alone.meta["engine"] == "compiled closed loop"
        np.testing.assert_array_equal(batch.x[i], alone.x)
        np.testing.assert_array_equal(batch.u[i], alone.u)
        np.testing.assert_array_equal(batch.y[i], alone.y)
        assert batch.events[i] == tuple(alone.events)
    # The stuck carts stayed exactly at rest between their stick and their next slip.
    for i, row in enumerate(batch.events):
        for n, e in enumerate(row):
            nxt = row[n + 1] if n + 1 < len(row) else None
            if e.kind is EventKind.STICK:
                t_end = batch.t[-1] if nxt is None else nxt.t
                inside = (batch.t > e.t) & (batch.t <= t_end)
                assert np.all(batch.x[i, inside, 3] == 0.0)
                assert np.all(batch.x[i, inside, 2] == e.position)


def test_lane_batch_equals_the_serial_kernel_with_noise(monkeypatch):
    X0, ctrls = _scenarios()
    lqr = pendulum_lqr(plants.CartPendulum()).controller
    X0[6:12] = [0.04, 0.0, 0.0, 0.0]  # some upright under the LQR
    kw = {"x0_batch": X0, "sensors": "default", "seed": 9}
    rig = plants.CartPendulum()
    lanes = plants.simulate_batch(rig, 1.0, controller=[lqr] * len(X0), **kw)
    # No room for events in the parallel slices: every trajectory re-runs serially.
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", 0)
    serial = plants.simulate_batch(rig, 1.0, controller=[lqr] * len(X0), **kw)
    _same_bits(lanes, serial)
    monkeypatch.undo()
    other = plants.simulate_batch(rig, 1.0, controller=ctrls, x0_batch=X0)
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", 0)
    _same_bits(other, plants.simulate_batch(rig, 1.0, controller=ctrls, x0_batch=X0))


def test_lane_blocks_side_by_side_equal_the_serial_kernel(monkeypatch):
    # 150 trajectories: three blocks of 52, 52 and 46 lanes (two threads share them), each
    # padded to LANE_WIDTH; every trajectory must get the serial kernel's bits and events.
    X0, ctrls = _scenarios()
    reps = 150 // len(ctrls) + 1
    X0, ctrls = np.tile(X0, (reps, 1))[:150], (ctrls * reps)[:150]
    X0[:, 3] += np.linspace(0.0, 0.05, 150)  # not 4 copies of the same runs
    assert _compiled_closed_loop._lane_width(150) == 52
    rig = plants.CartPendulum()
    lanes = plants.simulate_batch(rig, 0.4, controller=ctrls, x0_batch=X0)
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", 0)
    _same_bits(lanes, plants.simulate_batch(rig, 0.4, controller=ctrls, x0_batch=X0))


def test_fma_is_fused_where_the_cpu_has_it(trig):
    # (1 + e)(1 - e) - 1 = -e^2 exactly; with two roundings the product rounds to 1 first.
    e = 2.0**-30
    got = trig.fma(1.0 + e, 1.0 - e, -1.0)
    assert got == (-(e**2) if trig.HAS_FMA else 0.0)


def test_a_failing_lane_reports_what_the_serial_kernel_reports(monkeypatch):
    # One trajectory's rod spins so fast that RK4 overflows: the lane batch must stop it at
    # the same step with the same state as the serial kernel (and leave the others alone).
    from plants.errors import StepperFailure

    lqr = pendulum_lqr(plants.CartPendulum()).controller
    X0 = np.zeros((9, 4))
    X0[:, 0] = 0.02
    X0[6] = [0.0, 1e154, 0.0, 0.0]
    rig = plants.CartPendulum()

    def failure():
        with pytest.raises(StepperFailure) as caught:
            plants.simulate_batch(rig, 0.2, controller=[lqr] * 9, x0_batch=X0)
        return caught.value

    lanes = failure()
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", 0)
    serial = failure()
    assert (lanes.t, lanes.x) == (serial.t, serial.x)
    assert lanes.t == 0.0 and all(math.isfinite(v) for v in lanes.x)


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_lane_status_rows_equal_the_serial_kernels(monkeypatch):
    # The lane kernel's per-trajectory status (code, samples completed, time, crowded steps,
    # events) and failure rows must be the serial kernel's: a rod spun until RK4 overflows
    # (a physics failure), a command that overflows after a few samples (the cart slides
    # past 1.797 m: 1e308 * x is inf), and trajectories that run to the end.
    from controllers.errors import NonFiniteCommand
    from plants.errors import StepperFailure

    module = _compiled_closed_loop.kernels()
    calls = []
    inner = module.closed_loop_lanes

    def grab(*args):
        calls.append(args)
        return inner(*args)

    monkeypatch.setattr(module, "closed_loop_lanes", grab)
    rig = plants.CartPendulum()
    lqr = pendulum_lqr(rig).controller

    def lti(gain):
        return LTIController(
            control.ss([[0.0]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, gain, 0.0]], 0.01)
        )

    for x_bad, ctrls, error in (
        ([0.0, 1e154, 0.0, 0.0], [lqr] * 7, StepperFailure),
        ([0.0, 0.0, 1.7969, 0.5], [lti(1.0)] * 4 + [lti(1e308)] + [lti(1.0)] * 2, NonFiniteCommand),
    ):
        X0 = np.zeros((7, 4))
        X0[:, 0] = np.linspace(-0.03, 0.03, 7)
        X0[4] = x_bad
        n_calls = len(calls)
        with pytest.raises(error):
            plants.simulate_batch(rig, 0.3, controller=ctrls, x0_batch=X0)
        assert len(calls) == n_calls + 1  # the lane kernel ran
        args = calls[-1]
        status, bad = args[-2], args[-1]
        st, bd = np.zeros_like(status), np.zeros_like(bad)
        lane_out = [a.transpose(2, 0, 1) for a in args[24:28]]  # time-major in the kernel
        serial_out = [np.empty(a.shape) for a in lane_out]
        module.closed_loop_serial(*args[:23], np.empty(0), *serial_out, st, bd)
        np.testing.assert_array_equal(status, st)
        np.testing.assert_array_equal(bad, bd)
        ran = [0, 1, 2, 3, 5, 6]
        for a, b in zip(lane_out, serial_out, strict=True):
            np.testing.assert_array_equal(a[ran], b[ran])
        rows = lane_out[0].shape[1]
        assert status[4, 0] != module.RUN_OK and 0 < status[4, 1] < rows
        assert np.all(status[ran, 1] == rows)
