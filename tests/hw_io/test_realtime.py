"""Deadline bookkeeping of the real-time loop (logic, not timing) and the RT context."""

from __future__ import annotations

import gc
import os
import time

import pytest

from hw_io.realtime import DeadlineClock, RealtimeSettings, realtime_context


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
