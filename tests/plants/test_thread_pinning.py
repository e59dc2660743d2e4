"""Pinning numba's workers (plants._thread_pinning): by default each worker on its own CPU
after the first parallel batch (off with FRICTIONLAB_PIN_THREADS=0, again in a forked child),
the launching thread untouched, undone by unpin, the pin kernel loaded from numba's disk cache
in a new process, and the batch's bits unchanged by where the threads ran."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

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


def _pinnable() -> tuple[int, list[int]]:
    """numba's thread count and the allowed CPUs, or skip if nothing can be pinned."""
    import numba

    allowed = sorted(os.sched_getaffinity(0))
    threads = numba.get_num_threads()
    if threads < 2 or len(allowed) < threads:
        pytest.skip(f"{threads} numba thread(s) on {len(allowed)} CPU(s): nothing to pin")
    return threads, allowed


def _ran_on() -> list[tuple[int, int]]:
    """(numba thread id, CPU from sched_getcpu) of each of 64 prange iterations."""
    from plants import _thread_pinning_kernel

    out = np.full((64, 2), -1, dtype=np.int64)
    _thread_pinning_kernel.worker_cpus(out)
    return [(int(t), int(c)) for t, c in out]


def test_workers_pinned_one_per_cpu_then_released():
    import numba

    # First a parallel batch: it chooses the (fork-safe) threading layer (numba's
    # get_num_threads() would launch the threads with numba's default layer) and, by
    # default, pins the workers.
    before = _batch()
    threads, allowed = _pinnable()
    if numba.threading_layer() != "workqueue":
        assert _thread_pinning.pin_worker_threads() is None  # only workqueue is pinned
        return
    main_thread = frozenset(os.sched_getaffinity(0))
    was_pinned = _thread_pinning.pinned_cpus()
    try:
        cpus = _thread_pinning.pin_worker_threads()
        assert cpus == allowed[:threads]
        assert _thread_pinning.pinned_cpus() == cpus
        singles = sorted(next(iter(a)) for a in _affinities() if len(a) == 1)
        assert singles == cpus  # one worker on each chosen CPU
        assert frozenset(os.sched_getaffinity(0)) == main_thread
        # Worker t really runs on cpus[t] (libc's sched_getcpu inside the prange).
        assert all(cpu == cpus[t] for t, cpu in _ran_on())
        after = _batch()
        for name in ("x", "y", "u"):
            assert np.array_equal(getattr(before, name), getattr(after, name))
    finally:
        assert _thread_pinning.unpin_worker_threads()
    assert _thread_pinning.pinned_cpus() is None
    assert all(a == frozenset(allowed) for a in _affinities())
    _batch()  # released stays released: the default pins once per process
    assert _thread_pinning.pinned_cpus() is None
    if was_pinned is not None:
        assert _thread_pinning.pin_worker_threads() == was_pinned  # as the other tests had it


def test_whole_pool_pinned_under_set_num_threads_one():
    import numba

    _batch()
    threads, allowed = _pinnable()
    if numba.threading_layer() != "workqueue":
        pytest.skip("only the workqueue layer is pinned")
    was_pinned = _thread_pinning.pinned_cpus()
    numba.set_num_threads(1)
    try:
        assert _thread_pinning.unpin_worker_threads()
        assert all(a == frozenset(allowed) for a in _affinities())
        assert _thread_pinning.pin_worker_threads() == allowed[:threads]
        assert numba.get_num_threads() == 1  # the caller's choice restored
    finally:
        numba.set_num_threads(threads)
    # Every worker of the pool pinned, not only the one a 1-thread launch would use.
    assert sorted(next(iter(a)) for a in _affinities() if len(a) == 1) == allowed[:threads]
    assert all(cpu == allowed[t] for t, cpu in _ran_on())
    if was_pinned is None:
        assert _thread_pinning.unpin_worker_threads()


def test_bad_cpu_lists_pin_nothing():
    import numba

    _batch()
    was_pinned = _thread_pinning.pinned_cpus()
    assert _thread_pinning.pin_worker_threads([10_000] * numba.get_num_threads()) is None
    assert _thread_pinning.pin_worker_threads([]) is None
    assert _thread_pinning.pinned_cpus() == was_pinned


def test_pin_switch_reads_zero_as_off(monkeypatch):
    for value, on in (("0", False), (" 0 ", False), ("1", True), ("", True)):
        monkeypatch.setenv(_thread_pinning.PIN_ENV, value)
        assert _thread_pinning.enabled() is on
    monkeypatch.delenv(_thread_pinning.PIN_ENV)
    assert _thread_pinning.enabled() is True


_CHILD = textwrap.dedent(
    """
    import json, os
    import numpy as np
    import numba
    import plants
    from controllers.state_feedback import pendulum_lqr
    from plants import _thread_pinning, _thread_pinning_kernel as kernel

    rig = plants.CartPendulum()
    X0 = np.zeros((130, 4))

    def batch():
        plants.simulate_batch(rig, 0.1, controller=pendulum_lqr(rig).controller, x0_batch=X0)

    def state():
        out = np.full((64, 2), -1, dtype=np.int64)
        kernel.worker_cpus(out)
        return {
            "pinned": _thread_pinning.pinned_cpus(),
            "singles": sorted(
                next(iter(a))
                for a in (os.sched_getaffinity(int(t)) for t in os.listdir("/proc/self/task"))
                if len(a) == 1
            ),
            "ran_on": out.tolist(),
        }

    batch()
    report = dict(state(), layer=numba.threading_layer(), threads=numba.get_num_threads())
    report["cache_hits"] = sum(kernel.pin.stats.cache_hits.values())
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # a forked child: new workers, pinned after its first launch
        os.close(read)
        batch()
        os.write(write, json.dumps(state()).encode())
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as pipe:
        report["child"] = json.loads(pipe.read())
    os.waitpid(pid, 0)
    print(json.dumps(report))
    """
)


def _run_child(pin_env: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in (_thread_pinning.PIN_ENV,)}
    env.pop("NUMBA_THREADING_LAYER", None)  # the library's choice
    if pin_env is not None:
        env[_thread_pinning.PIN_ENV] = pin_env
    done = subprocess.run(
        [sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _pinned_as_reported(state: dict, cpus: list[int]) -> None:
    assert state["pinned"] == cpus
    assert state["singles"] == cpus
    assert all(cpu == cpus[t] for t, cpu in state["ran_on"])


def test_new_process_pins_by_default_from_the_disk_cache_and_so_does_its_fork():
    _run_child(None)  # compiles the pin kernel if no process did yet, and caches it
    report = _run_child(None)
    allowed = sorted(os.sched_getaffinity(0))
    if report["layer"] != "workqueue" or report["threads"] < 2 or len(allowed) < report["threads"]:
        pytest.skip(f"nothing to pin: {report['layer']}, {report['threads']} thread(s)")
    assert report["cache_hits"] == 1  # loaded, not compiled
    cpus = allowed[: report["threads"]]
    _pinned_as_reported(report, cpus)
    _pinned_as_reported(report["child"], cpus)


def test_pinning_turned_off_leaves_workers_to_the_os():
    report = _run_child("0")
    for state in (report, report["child"]):
        assert state["pinned"] is None and state["singles"] == []
