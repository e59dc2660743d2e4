"""Pin numba's worker threads one to a CPU, for the parallel batch (the default, Linux only).

Why: on a VM whose scheduler packs runnable threads onto as few vCPUs as it can (seen on
the 2-vCPU development machine, kernel knob ``sched_vcpu_pack``), the two workers of numba's
"workqueue" pool were often woken on the same vCPU and ran one after the other for a whole
batch call: the B = 1000 x 1 s lane kernel then took as long on 2 threads as on 1
(~14 ms wall, ~14 ms CPU), and the load balancer split them only after tens of ms (why a
10 s batch still scaled ~1.7x). Pinned, every call runs on both vCPUs.

Default: after the first parallel launch of the compiled closed loop in a process (which
chooses numba's threading layer), :func:`pin_by_default` pins worker ``t`` to the ``t``-th
CPU the process may use, if numba runs the "workqueue" layer with at least 2 threads and
there are at least as many allowed CPUs (``os.sched_getaffinity``; threads: the pool's
``NUMBA_NUM_THREADS``, whatever ``numba.set_num_threads`` asks for). This changes numba's
shared thread pool for the whole process: every later parallel numba function runs its
chunks on those CPUs. The launching (user's) thread is never pinned; nor are TBB and OpenMP,
which run chunks on the launching thread too. A forked child starts new, unpinned workers
and pins them after its own first launch. Turn it off with the environment variable
:data:`PIN_ENV` = ``0`` (read at that first launch); :func:`pin_worker_threads` and
:func:`unpin_worker_threads` pin and release by hand (released stays released).

The pin kernel calls libc by symbol name (:mod:`plants._thread_pinning_kernel`), so numba's
disk cache keeps it: a new process loads it in a few ms instead of ~0.3 s of JIT.
"""

from __future__ import annotations

import logging
import os
from typing import Any

import numpy as np

_log = logging.getLogger(__name__)

#: Environment variable: ``0`` stops the compiled closed loop pinning numba's workers.
PIN_ENV = "FRICTIONLAB_PIN_THREADS"
#: Words of a ``cpu_set_t`` (1024 bits) as uint64.
_MASK_WORDS = 16

_pinned: list[int] | None = None
#: True once :func:`pin_by_default` has decided, in this process.
_default_decided = False


def _forget_in_child() -> None:
    """A forked child's workqueue starts new, unpinned workers: pin them after its first
    launch again."""
    global _pinned, _default_decided
    _pinned = None
    _default_decided = False


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_forget_in_child)


def pinned_cpus() -> list[int] | None:
    """The CPUs numba's workers were pinned to (worker ``t`` to entry ``t``), or None."""
    return None if _pinned is None else list(_pinned)


def enabled() -> bool:
    """False if :data:`PIN_ENV` is ``0`` (pinning turned off), else True (the default)."""
    return os.environ.get(PIN_ENV, "").strip() != "0"


def pin_by_default() -> list[int] | None:
    """The library's default, once per process (again in a forked child): pin numba's
    workers as :func:`pin_worker_threads` does, unless :func:`enabled` is False.

    Call after a parallel launch (the threading layer is chosen then). Returns the CPUs
    pinned now, or None (already decided, turned off, or nothing to pin).
    """
    global _default_decided
    if _default_decided:
        return None
    _default_decided = True
    if not enabled() or _pinned is not None:
        return None
    return pin_worker_threads()


def _kernel() -> Any:
    """The parallel function that pins each worker (from numba's disk cache after the first
    compile: :mod:`plants._thread_pinning_kernel`)."""
    from plants import _thread_pinning_kernel

    return _thread_pinning_kernel.pin


def _masks(cpu_sets: list[list[int]]) -> np.ndarray:
    """``cpu_set_t`` bit masks, one row per worker."""
    masks = np.zeros((len(cpu_sets), _MASK_WORDS), dtype=np.uint64)
    for t, cpus in enumerate(cpu_sets):
        for cpu in cpus:
            masks[t, cpu // 64] |= np.uint64(1) << np.uint64(cpu % 64)
    return masks


def _workqueue_running() -> bool:
    """True if numba's threads run the "workqueue" layer (False before any parallel launch:
    ``numba.get_num_threads()`` would launch them, with whatever layer is configured then)."""
    import numba

    try:
        return bool(numba.threading_layer() == "workqueue")
    except ValueError:  # no parallel launch yet: the layer is not chosen
        return False


def _pool_size() -> int:
    """Workers in numba's pool (``NUMBA_NUM_THREADS``), whatever ``numba.set_num_threads``
    asked for on the calling thread."""
    import numba

    config: Any = numba.config  # numba ships no type stubs for its config
    return int(config.NUMBA_NUM_THREADS)


def _apply(cpu_sets: list[list[int]]) -> bool:
    """Worker ``t`` restricted to ``cpu_sets[t]`` (one set per worker of the pool); True if
    all took. The calling thread's ``numba.set_num_threads`` is lifted for the launch, so
    every worker gets its chunk (one each), then restored."""
    import numba

    result = np.full(len(cpu_sets), -1, dtype=np.int64)
    asked = numba.get_num_threads()
    numba.set_num_threads(len(cpu_sets))
    try:
        _kernel()(_masks(cpu_sets), result)
    finally:
        numba.set_num_threads(asked)
    if np.any(result != 0):
        _log.warning(
            "numba worker affinity not set (sched_setaffinity results %s)", result.tolist()
        )
        return False
    return True


def pin_worker_threads(cpus: list[int] | None = None) -> list[int] | None:
    """Pin numba's worker ``t`` to ``cpus[t]``; returns the CPUs used or None.

    Parameters
    ----------
    cpus : list of int, optional
        CPU numbers, at least one per worker of numba's pool (``NUMBA_NUM_THREADS``, not
        lowered by ``numba.set_num_threads``); default the process's allowed CPUs in order.

    Returns
    -------
    list of int or None
        The CPU of each worker, or None where nothing was pinned: not Linux, numba missing,
        no parallel numba launch yet (the layer is chosen at the first), a threading layer
        other than "workqueue", one thread, fewer (allowed) CPUs than threads, or a failed
        ``sched_setaffinity`` (logged).
    """
    global _pinned
    if not hasattr(os, "sched_getaffinity"):
        return None
    try:
        import numba  # noqa: F401  (without numba there is nothing to pin)
    except ImportError:
        return None
    if not _workqueue_running():
        return None
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed if cpus is None else [int(c) for c in cpus]
    threads = _pool_size()
    if threads < 2 or len(chosen) < threads or any(c not in allowed for c in chosen):
        return None
    if not _apply([[cpu] for cpu in chosen[:threads]]):
        return None
    _pinned = chosen[:threads]
    _log.info("numba worker threads pinned to CPUs %s", _pinned)
    return list(_pinned)


def unpin_worker_threads() -> bool:
    """Let numba's workers run on every CPU the process may use again; True if done."""
    global _pinned
    if not hasattr(os, "sched_getaffinity"):
        return False
    if not _workqueue_running():
        return False
    allowed = sorted(os.sched_getaffinity(0))
    if not _apply([allowed] * _pool_size()):
        return False
    _pinned = None
    return True
