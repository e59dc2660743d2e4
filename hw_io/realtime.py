"""Real-time loop helpers: absolute deadlines, sleep-then-spin, GC out of the loop, SCHED_FIFO.

The loop period is kept against absolute deadlines ``t_k = t_0 + k·T`` on the monotonic clock, so
lateness never accumulates. :meth:`DeadlineClock.wait` sleeps until ``spin_s`` before the deadline
(the OS wakes threads late by tens of µs, more under load) and spins for the rest. An overrun (the
work of one period ending after the next deadline) is counted and its deadlines are skipped —
never caught up with a burst of late iterations.

:func:`realtime_context` disables and freezes the garbage collector (so no collection pause
hits the loop; objects allocated before the loop are moved out of the GC's generations) and, when
permitted, locks the process's memory (``mlockall(MCL_CURRENT | MCL_FUTURE)``: every mapped page
is faulted in and pinned, so the loop never waits on a page fault or a page-out), switches the
process to ``SCHED_FIFO`` and pins it to chosen CPUs, restoring all of it afterwards. When the OS
refuses, it logs a clear note (kept in :attr:`RealtimeReport.notes`) and goes on.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import logging
import os
import resource
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

_log = logging.getLogger(__name__)

#: ``mlockall`` flags of Linux on x86, ARM and RISC-V (``<sys/mman.h>``); other
#: architectures (PowerPC, SPARC, Alpha) use other values and get a note instead of a lock.
MCL_CURRENT = 1
MCL_FUTURE = 2
_LINUX_MCL_MACHINES = ("x86_64", "i686", "i386", "aarch64", "armv7l", "armv6l", "riscv64")


@dataclass(frozen=True)
class RealtimeSettings:
    """How hard to try for real-time behaviour.

    Attributes
    ----------
    fifo_priority : int or None
        ``SCHED_FIFO`` priority (1–99) to request (a logged note if the OS refuses); ``None``
        keeps the normal scheduler.
    cpus : frozenset of int or None
        CPUs to pin the process to; ``None`` leaves the affinity alone.
    freeze_gc : bool
        Disable and freeze the garbage collector for the loop's duration.
    spin_s : float
        Busy-wait this long before each deadline [s] instead of sleeping.
    lock_memory : bool
        ``mlockall(MCL_CURRENT | MCL_FUTURE)`` for the block (a logged note if the OS refuses:
        it needs ``CAP_IPC_LOCK`` or an ``RLIMIT_MEMLOCK`` above the process size). Every mapped
        page is made resident, so the resident size grows to the mapped size (hundreds of MB for
        a process that imports SciPy and the solvers).
    """

    fifo_priority: int | None = 50
    cpus: frozenset[int] | None = None
    freeze_gc: bool = True
    spin_s: float = 2e-4
    lock_memory: bool = True

    def __post_init__(self) -> None:
        if self.fifo_priority is not None and not 1 <= self.fifo_priority <= 99:
            raise ValueError(f"fifo_priority must be in [1, 99] or None; got {self.fifo_priority}")
        if not 0.0 <= self.spin_s <= 0.01:
            raise ValueError(f"spin_s must be in [0, 0.01] s; got {self.spin_s!r}")
        if self.cpus is not None and not self.cpus:
            raise ValueError("cpus must be None or a non-empty set of CPU numbers")


@dataclass(frozen=True)
class RealtimeReport:
    """What :func:`realtime_context` obtained.

    Attributes
    ----------
    fifo : bool
        ``SCHED_FIFO`` was applied.
    affinity : frozenset of int or None
        The CPU set applied, ``None`` if unchanged.
    gc_frozen : bool
        The garbage collector was disabled and frozen.
    notes : tuple of str
        Why something requested was not applied.
    memory_locked : bool
        ``mlockall`` succeeded.
    """

    fifo: bool
    affinity: frozenset[int] | None
    gc_frozen: bool
    notes: tuple[str, ...]
    memory_locked: bool = False


def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name, use_errno=True)
    except OSError:
        return None


def lock_memory() -> str | None:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``; return ``None`` on success or why it failed.

    Returns
    -------
    str or None
        A note for the run summary when the lock was not applied (not Linux, no libc, an
        architecture with other flag values, or the OS refused, e.g. ``EPERM``/``ENOMEM``
        without ``CAP_IPC_LOCK`` and with a small ``RLIMIT_MEMLOCK``).
    """
    machine = os.uname().machine
    if os.uname().sysname != "Linux" or machine not in _LINUX_MCL_MACHINES:
        return f"memory not locked: mlockall flags unknown on {os.uname().sysname}/{machine}"
    libc = _libc()
    if libc is None or not hasattr(libc, "mlockall"):
        return "memory not locked: no mlockall in the C library"
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
        return None
    err = ctypes.get_errno()
    return (
        f"memory not locked: mlockall(MCL_CURRENT|MCL_FUTURE) failed with "
        f"{errno_name(err)} ({os.strerror(err)}); page faults may delay the loop (grant "
        "CAP_IPC_LOCK or raise the memlock limit, e.g. 'ulimit -l unlimited')"
    )


def unlock_memory() -> None:
    """``munlockall()``: undo :func:`lock_memory` (pages stay resident until reclaimed)."""
    libc = _libc()
    if libc is not None and hasattr(libc, "munlockall"):
        libc.munlockall()


def errno_name(err: int) -> str:
    """Symbolic name of an ``errno`` value (``"EPERM"``), or its number as text."""
    import errno

    return errno.errorcode.get(err, str(err))


@contextlib.contextmanager
def realtime_context(settings: RealtimeSettings) -> Iterator[RealtimeReport]:
    """Apply ``settings`` for the duration of a ``with`` block and restore afterwards."""
    notes: list[str] = []
    fifo = False
    old_policy = old_param = None
    if settings.fifo_priority is not None:
        try:
            old_policy = os.sched_getscheduler(0)
            old_param = os.sched_getparam(0)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(settings.fifo_priority))
            fifo = True
        except (AttributeError, PermissionError, OSError) as exc:
            notes.append(
                f"SCHED_FIFO priority {settings.fifo_priority} not permitted ({exc}); running "
                "with the normal scheduler (grant CAP_SYS_NICE or an rtprio limit to enable it)"
            )
    affinity = None
    old_affinity = None
    if settings.cpus is not None:
        try:
            old_affinity = os.sched_getaffinity(0)
            os.sched_setaffinity(0, settings.cpus)
            affinity = frozenset(settings.cpus)
        except (AttributeError, PermissionError, OSError) as exc:
            notes.append(f"CPU affinity {sorted(settings.cpus)} not applied ({exc})")
    gc_was_enabled = gc.isenabled()
    if settings.freeze_gc:
        gc.collect()
        gc.disable()
        gc.freeze()
    memory_locked = False
    if settings.lock_memory:
        note = lock_memory()
        memory_locked = note is None
        if note is not None:
            notes.append(note)
    for note in notes:
        _log.warning("%s", note)
    report = RealtimeReport(fifo, affinity, settings.freeze_gc, tuple(notes), memory_locked)
    _log.info("real-time settings: %s", report)
    try:
        yield report
    finally:
        if settings.freeze_gc:
            gc.unfreeze()
            if gc_was_enabled:
                gc.enable()
        if memory_locked:
            unlock_memory()
        if old_affinity is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, old_affinity)
        if fifo and old_policy is not None and old_param is not None:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(0, old_policy, old_param)


#: ``getrusage`` of the calling thread where the OS has it (Linux), else of the process.
_RUSAGE_WHO = getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF)


class ThreadUsage(NamedTuple):
    """Cumulative resource use of one thread, read by :class:`ThreadProbe`.

    Differences of two readings tell why a stretch of wall time was slow: CPU time close to
    the wall time is computation; ``run_delay_ns`` is time the thread was runnable but waited
    for a CPU (other tasks of equal or higher priority, or the kernel); wall time in neither is
    a voluntary wait (``sleeps`` > 0: ``select``, ``sleep``, a lock in a system call) or, with
    no sleep, interrupts or (on a virtual machine) time the hypervisor did not run the vCPU; ``page_faults`` are pages touched for the first time (none once memory is
    locked and pre-faulted); ``preemptions`` count involuntary context switches.

    Attributes
    ----------
    cpu_ns : int
        CPU time of the thread [ns] (``CLOCK_THREAD_CPUTIME_ID``).
    run_delay_ns : int
        Time spent runnable, waiting for a CPU [ns] (``/proc/thread-self/schedstat``; 0 where
        the kernel does not provide it).
    page_faults : int
        Minor + major page faults.
    preemptions : int
        Involuntary context switches.
    sleeps : int
        Voluntary context switches: the thread blocked (a sleep, ``select``, or a system call
        waiting for a lock or a kernel worker).
    """

    cpu_ns: int
    run_delay_ns: int
    page_faults: int
    preemptions: int
    sleeps: int


class ThreadProbe:
    """Cheap readings of the calling thread's CPU time, run-queue delay, faults and preemptions.

    Create it on the thread to be observed (the schedstat file is that thread's); one
    :meth:`read` costs three system calls (about 5–10 µs). :meth:`close` releases the file.

    Examples
    --------
    >>> probe = ThreadProbe()
    >>> a = probe.read()
    >>> _ = sum(range(100_000))
    >>> b = probe.read()
    >>> b.cpu_ns > a.cpu_ns and b.run_delay_ns >= a.run_delay_ns
    True
    >>> probe.close()
    """

    def __init__(self) -> None:
        self._fd: int | None
        try:
            self._fd = os.open("/proc/thread-self/schedstat", os.O_RDONLY)
        except OSError:
            self._fd = None

    def read(self) -> ThreadUsage:
        """The thread's cumulative usage now."""
        cpu_ns = time.thread_time_ns()
        run_delay_ns = 0
        if self._fd is not None:
            run_delay_ns = int(os.pread(self._fd, 96, 0).split()[1])
        ru = resource.getrusage(_RUSAGE_WHO)
        return ThreadUsage(
            cpu_ns, run_delay_ns, ru.ru_minflt + ru.ru_majflt, ru.ru_nivcsw, ru.ru_nvcsw
        )

    def close(self) -> None:
        """Close the schedstat file (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


class DeadlineClock:
    """Absolute-deadline ticks at a fixed period on :func:`time.monotonic_ns`.

    Parameters
    ----------
    period_s : float
        Loop period [s].
    spin_s : float
        Busy-wait window before each deadline [s].
    start_ns : int or None
        First deadline [ns, monotonic]; default now.

    Attributes
    ----------
    ticks : int
        Deadlines served.
    missed : int
        Deadlines skipped because an iteration overran.
    """

    def __init__(
        self, period_s: float, *, spin_s: float = 2e-4, start_ns: int | None = None
    ) -> None:
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0; got {period_s!r}")
        self.period_ns = round(period_s * 1e9)
        self.spin_ns = round(spin_s * 1e9)
        self.deadline_ns = time.monotonic_ns() if start_ns is None else int(start_ns)
        self.ticks = 0
        self.missed = 0

    def wait(self) -> int:
        """Sleep then spin until the current deadline; return the lateness [ns] (>= 0)."""
        target = self.deadline_ns
        now = time.monotonic_ns()
        sleep_ns = target - now - self.spin_ns
        if sleep_ns > 0:
            time.sleep(sleep_ns * 1e-9)
        now = time.monotonic_ns()
        while now < target:
            now = time.monotonic_ns()
        return now - target

    def advance(self) -> int:
        """Move to the next deadline after finishing an iteration; return deadlines skipped.

        If the iteration ended after the next deadline, that deadline (and any later ones
        already passed) is skipped and counted in :attr:`missed`.
        """
        self.ticks += 1
        self.deadline_ns += self.period_ns
        now = time.monotonic_ns()
        if now <= self.deadline_ns:
            return 0
        skipped = (now - self.deadline_ns) // self.period_ns + 1
        self.deadline_ns += skipped * self.period_ns
        self.missed += skipped
        return int(skipped)
