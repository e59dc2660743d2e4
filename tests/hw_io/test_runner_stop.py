"""The safe stop goes out before the loop leaves its real-time context (whose exit — munlockall,
the GC back on — can outlast the device's watchdog)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

import pytest

import hw_io.runner as runner
from frictionlab.controller_registry import build_controller
from hw_io.emulator import AppliedEvent, EmulatorConfig
from hw_io.realtime import RealtimeReport, RealtimeSettings
from hw_io.runlog import load_run_log
from hw_io.runner import RunOptions, StopReason, run
from tests.hw_io.helpers import emulator, rows

SLOW_EXIT_S = 0.3  # three times the device's 0.1 s watchdog below


@pytest.mark.slow
def test_zero_command_and_disarm_precede_a_slow_real_time_exit(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    @contextlib.contextmanager
    def slow_exit(settings: RealtimeSettings) -> Iterator[RealtimeReport]:
        try:
            yield RealtimeReport(False, None, False, ())
        finally:
            time.sleep(SLOW_EXIT_S)

    monkeypatch.setattr(runner, "realtime_context", slow_exit)
    rate_hz = 100.0
    config = EmulatorConfig(
        "pendulum", rate_hz=rate_hz, watchdog_periods=10.0, x0=(0.0, 0.0, 0.0, 0.0), seed=8,
        applied_log=str(tmp_path / "device.fllog"),
    )  # fmt: skip
    controller = build_controller("pendulum-lqg", sample_time_s=1.0 / rate_hz)
    with emulator(config) as emu:
        summary = run(controller, emu.port, RunOptions(duration_s=0.5, silence_timeout_s=0.3))
        time.sleep(SLOW_EXIT_S)
    assert summary.stop_reason is StopReason.COMPLETED, summary.stop_detail
    assert emu.report is not None and emu.report.faults == ()  # no watchdog at the end
    device = load_run_log(tmp_path / "device.fllog")
    applied = rows(device, AppliedEvent.COMMAND)
    assert device.u[applied[-1], 0] == 0.0 and len(rows(device, AppliedEvent.SAFETY_ZERO)) == 0
