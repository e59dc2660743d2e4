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
