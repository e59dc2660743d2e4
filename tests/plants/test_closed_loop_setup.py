"""The compiled closed loop's set-up shortcuts give the Python loop's results.

No noise array is built for sensors without noise (the kernels read it only for a noisy
channel), the constant disturbance is a read-only broadcast view, and the event rows are
gathered from the kernel's slices only when first read, merged with a serial re-run's.
References: the Python-stepped controller (the protocol only) on the same batch, as in
test_compiled_closed_loop.py, and the generator's state (nothing drawn without noise).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import plants
from controllers.state_feedback import pendulum_lqr
from plants import _compiled_closed_loop, _compiled_pendulum
from plants._pendulum_kernels import EVENTS_PER_STEP_BOUND
from plants.sensors import SensorChannel, SensorSuite, ideal_sensors
from tests.plants.test_compiled_closed_loop import Hidden  # the protocol-only controller

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the compiled closed loop is optional",
)


@pytest.fixture(scope="module")
def lqr():
    return pendulum_lqr(plants.CartPendulum()).controller


def _x0():
    X0 = np.zeros((5, 4))
    X0[:, 0] = [0.05, 0.0, -0.04, 0.001, 0.02]  # 3, 0, 2, 1 and 1 events in 2 s
    return X0


def test_no_noise_array_without_noisy_channels():
    rig = plants.CartPendulum()
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    # Quantised but noise-free channels: the kernels never read the noise.
    quiet = SensorSuite(tuple(SensorChannel(quantum=1e-3) for _ in range(rig.n_outputs)))
    for suite in (ideal_sensors(rig.n_outputs), quiet):
        Z = _compiled_closed_loop._noise(suite, rng, 1000, 101)
        assert Z is _compiled_closed_loop._NO_NOISE
    assert rng.bit_generator.state == state  # nothing drawn, as on the Python path
    noisy = rig.default_sensors()
    stds = np.array([c.noise_std for c in noisy.channels])
    assert np.any(stds > 0)
    Z = _compiled_closed_loop._noise(noisy, rng, 4, 3)
    assert Z.shape == (4, 3, stds.size) and np.all(Z[:, :, stds == 0] == 0.0)
    assert np.all(Z[:, :, stds > 0] != 0.0)


def test_quantised_noise_free_batch_equals_the_python_loop(lqr):
    rig = plants.CartPendulum()
    quiet = SensorSuite(tuple(SensorChannel(quantum=1e-3) for _ in range(rig.n_outputs)))
    kw = {"x0_batch": _x0(), "sensors": quiet}
    a = plants.simulate_batch(rig, 0.5, controller=lqr, **kw)
    b = plants.simulate_batch(rig, 0.5, controller=Hidden(lqr), **kw)
    assert a.meta["engine"] == "compiled closed loop"
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)


def test_held_disturbance_is_a_read_only_view_equal_to_the_python_loop(lqr):
    rig = plants.CartPendulum()
    kw = {"x0_batch": _x0(), "disturbance": [[0.3], [0.0], [-0.2], [0.1], [0.05]]}
    a = plants.simulate_batch(rig, 0.5, controller=lqr, **kw)
    b = plants.simulate_batch(rig, 0.5, controller=Hidden(lqr), **kw)
    assert a.meta["engine"] == "compiled closed loop" and not a.d.flags.writeable
    np.testing.assert_array_equal(a.d, b.d)
    assert a.trajectory(2).d[:, 0].tolist() == [-0.2] * a.t.size  # a writeable copy
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)


def test_events_gathered_on_first_read_with_a_serial_rerun(lqr, monkeypatch):
    # Reference: the Python loop (to rounding) and the lanes without overflow (bit for bit:
    # lane = serial). With room for bound + 1 rows the trajectories with more than one event
    # overflow their slices and are re-run serially, the others keep theirs: the merged rows
    # must be the same.
    rig = plants.CartPendulum()
    py = plants.simulate_batch(rig, 2.0, controller=Hidden(lqr), x0_batch=_x0())
    lanes = plants.simulate_batch(rig, 2.0, controller=lqr, x0_batch=_x0())
    monkeypatch.setattr(_compiled_closed_loop, "EVENTS_PER_TRAJECTORY", EVENTS_PER_STEP_BOUND + 1)
    mixed = plants.simulate_batch(rig, 2.0, controller=lqr, x0_batch=_x0())
    for ev, used, serial in ((lanes.events, 3, 0), (mixed.events, 2, 1)):
        assert ev._rows is None  # not gathered yet
        # Held until then: the used rows of the slices (the most any trajectory kept), not
        # the whole buffer, and in the mixed run trajectory 0's serial re-run (3 events).
        pieces = ev._gather.args[0]
        assert [p.args[0].shape for p in pieces[:1]] == [(5, used, 5)]
        assert [p.args[0].shape for p in pieces[1:]] == [(3, 5)] * serial
        assert ev.counts.tolist() == [len(e) for e in py.events] == [3, 0, 2, 1, 1]
    assert pickle.loads(pickle.dumps(mixed.events)) == lanes.events  # by value; gathers
    assert mixed.events._rows is not None
    np.testing.assert_array_equal(mixed.events.rows, lanes.events.rows)
    assert mixed.events.rows[:, 0].tolist() == [0, 0, 0, 2, 2, 3, 4]
    for mine, theirs in zip(mixed.events, py.events, strict=True):
        assert [(e.kind, e.joint) for e in mine] == [(e.kind, e.joint) for e in theirs]
        assert all(abs(x.t - y.t) <= 1e-12 for x, y in zip(mine, theirs, strict=True))
