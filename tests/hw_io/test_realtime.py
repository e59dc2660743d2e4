"""Deadline bookkeeping of the real-time loop (logic, not timing) and the RT context."""

from __future__ import annotations

import gc
import json
import mmap
import os
import subprocess
import sys
import textwrap
import time

import pytest

from hw_io.realtime import DeadlineClock, RealtimeSettings, ThreadProbe, realtime_context


def test_overrun_is_counted_and_skipped_not_caught_up() -> None:
    clock = DeadlineClock(0.002, spin_s=0.0)
    first = clock.deadline_ns
    clock.wait()
    time.sleep(0.0071)  # an iteration that overruns by more than three periods
    skipped = clock.advance()
    assert skipped >= 3 and clock.missed == skipped
    # The next deadline is on the original grid and in the future: no burst of late ticks.
    assert (clock.deadline_ns - first) % clock.period_ns == 0
    assert clock.deadline_ns > time.monotonic_ns()


def test_wait_returns_non_negative_lateness_after_the_deadline() -> None:
    clock = DeadlineClock(0.001, spin_s=2e-4)
    for _ in range(5):
        late = clock.wait()
        assert late >= 0 and time.monotonic_ns() >= clock.deadline_ns
        clock.advance()
    with pytest.raises(ValueError, match="period_s"):
        DeadlineClock(0.0)


def test_realtime_context_freezes_gc_and_restores_everything() -> None:
    was_enabled = gc.isenabled()
    policy = os.sched_getscheduler(0)
    with realtime_context(RealtimeSettings(fifo_priority=10, freeze_gc=True)) as report:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        if report.fifo:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
        else:  # not permitted here: said so, not silently ignored
            assert any("SCHED_FIFO" in note for note in report.notes)
    assert gc.isenabled() == was_enabled and gc.get_freeze_count() == 0
    assert os.sched_getscheduler(0) == policy
    with pytest.raises(ValueError, match="fifo_priority"):
        RealtimeSettings(fifo_priority=0)


def _locked_kib() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmLck:"):
            return int(line.split()[1])
    raise AssertionError("no VmLck line in /proc/self/status")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")
def test_memory_lock_is_real_when_reported_and_undone_afterwards() -> None:
    settings = RealtimeSettings(fifo_priority=None, freeze_gc=False, lock_memory=True)
    with realtime_context(settings) as report:
        locked_kib = _locked_kib()
        if report.memory_locked:  # the kernel's own count of locked memory agrees
            assert locked_kib > 10_000
        else:  # refused here: the summary says so and why
            assert locked_kib == 0
            assert any(n.startswith("memory not locked") for n in report.notes)
    assert _locked_kib() == 0


def test_memory_lock_refused_is_reported_with_the_errno(monkeypatch: pytest.MonkeyPatch) -> None:
    import ctypes
    import errno

    import hw_io.realtime as rt

    class RefusingLibc:
        def mlockall(self, flags: int) -> int:
            assert flags == rt.MCL_CURRENT | rt.MCL_FUTURE
            ctypes.set_errno(errno.EPERM)
            return -1

        def munlockall(self) -> int:  # pragma: no cover - must not be called after a refusal
            raise AssertionError("munlockall after a refused mlockall")

    monkeypatch.setattr(rt, "_libc", RefusingLibc)
    settings = RealtimeSettings(fifo_priority=None, freeze_gc=False, lock_memory=True)
    with realtime_context(settings) as report:
        assert not report.memory_locked
    (note,) = report.notes
    assert note.startswith("memory not locked") and "EPERM" in note and "CAP_IPC_LOCK" in note
    with realtime_context(RealtimeSettings(fifo_priority=None, lock_memory=False)) as report:
        assert not report.memory_locked and report.notes == ()


# A child without CAP_IPC_LOCK and with a small RLIMIT_MEMLOCK: the kernel's own refusal of
# mlockall (mlock(2): EPERM when the limit is 0, ENOMEM when the process exceeds it), not a
# faked errno. The capability is dropped with capset(2) (capability(7): CAP_IPC_LOCK = 14).
_REFUSED_CHILD = textwrap.dedent(
    """
    import ctypes, json, resource, sys
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (limit, limit))
    libc = ctypes.CDLL(None, use_errno=True)

    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]

    class Data(ctypes.Structure):
        _fields_ = [(n, ctypes.c_uint32) for n in ("effective", "permitted", "inheritable")]

    header, data = Header(0x20080522, 0), (Data * 2)()  # _LINUX_CAPABILITY_VERSION_3
    assert libc.capget(ctypes.byref(header), data) == 0
    for d in data[:1]:  # CAP_IPC_LOCK = 14 lives in the first 32-bit word
        d.effective &= ~(1 << 14)
        d.permitted &= ~(1 << 14)
    assert libc.capset(ctypes.byref(header), data) == 0, ctypes.get_errno()
    from hw_io.realtime import lock_memory
    note = lock_memory()
    locked = [l for l in open("/proc/self/status") if l.startswith("VmLck:")][0].split()[1]
    print(json.dumps({"note": note, "locked_kib": int(locked)}))
    """
)


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="capset(2) and mlock limits are Linux"
)
@pytest.mark.parametrize(("limit_bytes", "errno_name"), [(0, "EPERM"), (64 * 1024, "ENOMEM")])
def test_memory_lock_really_refused_without_the_capability(
    limit_bytes: int, errno_name: str
) -> None:
    result = subprocess.run(
        [sys.executable, "-c", _REFUSED_CHILD, str(limit_bytes)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["locked_kib"] == 0  # nothing locked: the refusal is real
    note = out["note"]
    assert note is not None and note.startswith("memory not locked")
    assert errno_name in note and "CAP_IPC_LOCK" in note


def test_thread_probe_tells_computation_from_sleep_and_counts_first_touches() -> None:
    probe = ThreadProbe()
    try:
        # Sleeping 30 ms takes (almost) no CPU time.
        a = probe.read()
        time.sleep(0.03)
        b = probe.read()
        assert b.cpu_ns - a.cpu_ns < 5_000_000
        # Spinning for 30 ms of wall time: CPU time plus run-queue wait (disjoint) fit in it.
        a, start = probe.read(), time.monotonic_ns()
        while time.monotonic_ns() - start < 30_000_000:
            pass
        b, wall = probe.read(), time.monotonic_ns() - start
        assert 0 < (b.cpu_ns - a.cpu_ns) + (b.run_delay_ns - a.run_delay_ns) <= wall + 100_000
        # Touching fresh anonymous pages (no transparent huge pages): one fault per page.
        pages = 256
        size = pages * mmap.PAGESIZE
        region = mmap.mmap(-1, size)
        if hasattr(mmap, "MADV_NOHUGEPAGE"):
            region.madvise(mmap.MADV_NOHUGEPAGE)
        a = probe.read()
        for offset in range(0, size, mmap.PAGESIZE):
            region[offset] = 1
        b = probe.read()
        region.close()
        assert b.page_faults - a.page_faults >= pages
    finally:
        probe.close()
