"""Pinning numba's workers (plants._thread_pinning): each worker on its own CPU, the launching
thread untouched, undone by unpin, and the batch's bits unchanged by where the threads ran."""

from __future__ import annotations

import os

import numpy as np
import pytest

import plants
from controllers.state_feedback import pendulum_lqr
from plants import _compiled_pendulum, _thread_pinning

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None or not hasattr(os, "sched_getaffinity"),
    reason="needs numba (optional) and Linux CPU affinity",
)


def _affinities() -> list[frozenset[int]]:
    return [frozenset(os.sched_getaffinity(int(t))) for t in os.listdir("/proc/self/task")]


def _batch():
    rig = plants.CartPendulum()
    X0 = np.zeros((130, 4))
    X0[:, 0] = np.linspace(-0.05, 0.05, 130)
    return plants.simulate_batch(rig, 0.2, controller=pendulum_lqr(rig).controller, x0_batch=X0)


def test_workers_pinned_one_per_cpu_then_released():
    import numba

    # First a parallel batch: it chooses the (fork-safe) threading layer; numba's
    # get_num_threads() would launch the threads with numba's default layer.
    before = _batch()
    allowed = frozenset(os.sched_getaffinity(0))
    threads = numba.get_num_threads()
    if threads < 2 or len(allowed) < threads:
        pytest.skip(f"{threads} numba thread(s) on {len(allowed)} CPU(s): nothing to pin")
    if numba.threading_layer() != "workqueue":
        assert _thread_pinning.pin_worker_threads() is None  # only workqueue is pinned
        return
    main_thread = frozenset(os.sched_getaffinity(0))
    try:
        cpus = _thread_pinning.pin_worker_threads()
        assert cpus == sorted(allowed)[:threads]
        assert _thread_pinning.pinned_cpus() == cpus
        singles = sorted(next(iter(a)) for a in _affinities() if len(a) == 1)
        assert singles == cpus  # one worker on each chosen CPU
        assert frozenset(os.sched_getaffinity(0)) == main_thread
        after = _batch()
        for name in ("x", "y", "u"):
            assert np.array_equal(getattr(before, name), getattr(after, name))
    finally:
        assert _thread_pinning.unpin_worker_threads()
    assert _thread_pinning.pinned_cpus() is None
    assert all(a == allowed for a in _affinities())


def test_bad_cpu_lists_pin_nothing():
    import numba

    _batch()
    assert _thread_pinning.pin_worker_threads([10_000] * numba.get_num_threads()) is None
    assert _thread_pinning.pin_worker_threads([]) is None
    assert _thread_pinning.pinned_cpus() is None
