"""Pin numba's worker threads one to a CPU, for the parallel batch (opt-in, Linux only).

Why: on a VM whose scheduler packs runnable threads onto as few vCPUs as it can (seen on
the 2-vCPU development machine, kernel knob ``sched_vcpu_pack``), the two workers of numba's
"workqueue" pool were often woken on the same vCPU and ran one after the other for a whole
batch call: the B = 1000 x 1 s lane kernel then took as long on 2 threads as on 1
(~14 ms wall, ~14 ms CPU), and the load balancer split them only after tens of ms (why a
10 s batch still scaled ~1.7x). Pinned, every call runs on both vCPUs.

Pinning changes numba's shared thread pool for the whole process (every later parallel
numba function runs on those CPUs), so it is opt-in: :func:`pin_worker_threads`, or the
environment variable :data:`PIN_ENV` = ``1`` read by the compiled closed loop before its
first parallel launch. Only the "workqueue" layer is pinned: its workers run the chunks
while the launching thread waits; TBB and OpenMP run chunks on the launching thread too,
which is the user's thread and is never pinned here.
"""

from __future__ import annotations

import ctypes
import logging
import os
from typing import Any

import numpy as np

_log = logging.getLogger(__name__)

#: Environment variable: ``1`` makes the compiled closed loop pin numba's workers.
PIN_ENV = "FRICTIONLAB_PIN_THREADS"
#: Words of a ``cpu_set_t`` (1024 bits) as uint64.
_MASK_WORDS = 16

_pinned: list[int] | None = None
_pin_kernel: Any = None


def _forget_in_child() -> None:
    """A forked child's workqueue starts new, unpinned workers."""
    global _pinned
    _pinned = None


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_forget_in_child)


def pinned_cpus() -> list[int] | None:
    """The CPUs numba's workers were pinned to (worker ``t`` to entry ``t``), or None."""
    return None if _pinned is None else list(_pinned)


def requested() -> bool:
    """True if :data:`PIN_ENV` asks for pinning."""
    return os.environ.get(PIN_ENV, "").strip() == "1"


def _kernel() -> Any:
    """The parallel function that pins each worker (compiled on first use, not cached: it
    calls libc through ctypes, whose address numba's disk cache cannot keep)."""
    global _pin_kernel
    if _pin_kernel is None:
        import numba

        libc = ctypes.CDLL(None, use_errno=True)
        set_affinity = libc.sched_setaffinity
        set_affinity.restype = ctypes.c_int
        set_affinity.argtypes = (ctypes.c_int, ctypes.c_size_t, ctypes.c_void_p)
        nbytes = 8 * _MASK_WORDS

        @numba.njit(parallel=True)
        def pin(masks, result):  # pragma: no cover - compiled
            # One iteration per worker: each pins itself (pid 0: the calling thread) to
            # the mask of its thread id.
            for _ in numba.prange(masks.shape[0]):
                t = numba.get_thread_id()
                result[t] = set_affinity(0, nbytes, masks[t].ctypes.data)

        _pin_kernel = pin
    return _pin_kernel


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


def _apply(cpu_sets: list[list[int]]) -> bool:
    """Worker ``t`` restricted to ``cpu_sets[t]`` (one set per thread); True if all took."""
    result = np.full(len(cpu_sets), -1, dtype=np.int64)
    _kernel()(_masks(cpu_sets), result)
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
        CPU numbers, at least one per thread (``numba.get_num_threads()``); default the
        process's allowed CPUs in order.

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
        import numba
    except ImportError:
        return None
    if not _workqueue_running():
        return None
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed if cpus is None else [int(c) for c in cpus]
    threads = int(numba.get_num_threads())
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
    import numba

    if not _workqueue_running():
        return False
    allowed = sorted(os.sched_getaffinity(0))
    if not _apply([allowed] * int(numba.get_num_threads())):
        return False
    _pinned = None
    return True
