"""Safety on both ends of the link, through a real pty: host killed, rig silent, bad commands.

Each test runs the emulator in its own process; subprocesses have timeouts and are killed in
``finally`` blocks, so nothing outlives a failing test.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from controllers import NonFiniteCommand
from frictionlab.controller_registry import build_controller
from hw_io.emulator import AppliedEvent, EmulatorConfig, FaultInjection
from hw_io.errors import HandshakeMismatch
from hw_io.messages import DeviceFlags
from hw_io.runlog import load_run_log
from hw_io.runner import OutOfRange, RunOptions, StopReason, run
from tests.hw_io.helpers import emulator, rows

REPO = Path(__file__).resolve().parents[2]


def _wait_for_rows(path: Path, n: int, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists():
            try:
                got = load_run_log(path).data.shape[0]
            except Exception:  # header not written yet
                got = 0
            if got >= n:
                return got
        time.sleep(0.05)
    return -1


@pytest.mark.slow
def test_host_killed_mid_run_device_zeroes_within_3_periods_and_latches(tmp_path: Path) -> None:
    # 50 Hz: the 2-period watchdog (40 ms) is well above the scheduling stalls of a shared CI
    # machine, so only the host's death trips it.
    rate_hz = 50.0
    period = 1.0 / rate_hz
    device_log = tmp_path / "device.fllog"
    host_log = tmp_path / "host.fllog"
    config = EmulatorConfig(
        "pendulum",
        rate_hz=rate_hz,
        watchdog_periods=2.0,
        x0=(0.02, 0.0, 0.0, 0.0),
        seed=3,
        applied_log=str(device_log),
    )
    with emulator(config) as emu:
        host = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "frictionlab",
                "run",
                "pendulum",
                "--port",
                emu.port,
                "--controller",
                "pendulum-lqg",
                "--rate-hz",
                str(rate_hz),
                "--duration-s",
                "60",
                "--silence-timeout-s",
                "0.5",
                "--log",
                str(host_log),
            ],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        try:
            assert _wait_for_rows(host_log, 30, timeout_s=60.0) >= 30, "host did not start"
            assert host.poll() is None, "host stopped on its own"
            os.kill(host.pid, signal.SIGKILL)
            host.wait(timeout=10)
            time.sleep(0.4)  # let the device run on alone for 20 periods
        finally:
            if host.poll() is None:
                host.kill()
                host.wait(timeout=10)
            host.stderr.close()
    assert host.returncode == -signal.SIGKILL
    device = load_run_log(device_log)
    commands = rows(device, AppliedEvent.COMMAND)
    zeroed = rows(device, AppliedEvent.SAFETY_ZERO)
    assert commands.size >= 30 and zeroed.size >= 1
    t_last_command = device.t[commands[-1]]
    t_zero = device.t[zeroed[0]]
    assert zeroed[0] > commands[-1]  # zeroed after the last command, not before
    # The actuator is zero within 3 periods of the last command, hence of the host's death.
    assert 0.0 < t_zero - t_last_command <= 3 * period
    assert device.u[zeroed[0], 0] == 0.0
    assert next(e.detail["code"] for e in device.events if e.kind == "fault") == "WATCHDOG"
    # Latched: from then on the actuator stays at zero and no re-arm happened.
    after = device.t >= t_zero
    assert np.all(device.u[after, 0] == 0.0)
    flags = device.channels["aux.flags"][after].astype(int)
    assert np.all(flags & int(DeviceFlags.FAULT_LATCHED)) and not np.any(
        flags & int(DeviceFlags.ARMED)
    )
    assert not any(e.kind == "arm" and e.t > t_zero for e in device.events)
    # The killed host's log is readable up to its last flushed chunk.
    killed = load_run_log(host_log)
    assert not killed.complete and killed.data.shape[0] >= 30


def _quick_run(
    tmp_path: Path,
    controller,
    faults: FaultInjection | None = None,
    linger_s: float = 0.0,
    **options,
):
    config = EmulatorConfig(
        "pendulum",
        rate_hz=500.0,
        watchdog_periods=125.0,
        x0=(0.01, 0.0, 0.0, 0.0),
        seed=5,
        applied_log=str(tmp_path / "device.fllog"),
        faults=faults or FaultInjection(),
    )
    with emulator(config) as emu:
        summary = run(
            controller,
            emu.port,
            RunOptions(
                log_path=str(tmp_path / "host.fllog"), **{"silence_timeout_s": 0.5, **options}
            ),
        )
        time.sleep(linger_s)  # let the device handle what the host sent last
    return summary, emu.report, load_run_log(tmp_path / "device.fllog")


def _assert_safe_stop(summary, device, commands_expected_applied: int) -> None:
    applied = rows(device, AppliedEvent.COMMAND)
    assert np.all(np.isfinite(device.u))  # nothing non-finite ever reached the actuator
    assert applied.size == commands_expected_applied
    assert device.u[applied[-1], 0] == 0.0  # the host's last word: a zero command ...
    assert (
        device.t[rows(device, AppliedEvent.DISARM)[0]] >= device.t[applied[-1]]
    )  # ... then disarm


@pytest.mark.slow
def test_rig_silence_stops_the_host_safely(tmp_path: Path) -> None:
    controller = build_controller("pendulum-lqg", sample_time_s=0.002)
    summary, _, device = _quick_run(
        tmp_path,
        controller,
        FaultInjection(stall_at_s=0.5, stall_s=1.0),
        linger_s=1.2,
        duration_s=5.0,
        silence_timeout_s=0.05,
    )
    assert summary.stop_reason is StopReason.RIG_SILENT
    assert "no sensor sample" in summary.stop_detail
    assert summary.duration_s < 1.5  # stopped during the stall, not at the end of the run
    # The zero command and disarm sent at the stop reach the device after the stall.
    _assert_safe_stop(summary, device, summary.commands_sent + 1)
    host = load_run_log(tmp_path / "host.fllog")
    assert host.complete and host.summary["stop_reason"] == "rig_silent"


class _BadController:
    """Balances for a while (LQG), then misbehaves in the chosen way."""

    def __init__(self, mode: str, after: int, count: int | None = None) -> None:
        self.inner = build_controller("pendulum-lqg", sample_time_s=0.002)
        self.sample_time = self.inner.sample_time
        self.mode = mode
        self.after = after
        self.count = count
        self.calls = 0
        self.name = f"bad-{mode}"

    def reset(self) -> None:
        self.inner.reset()
        self.calls = 0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        self.calls += 1
        u = self.inner.step(t, y)
        if self.calls <= self.after or (
            self.count is not None and self.calls > self.after + self.count
        ):
            return u
        if self.mode == "nan":
            return np.array([math.nan])
        if self.mode == "inf":
            return np.array([math.inf])
        if self.mode == "raise":
            raise RuntimeError("solver exploded")
        if self.mode == "raise_nonfinite":  # as LTIController does when its state overflows
            raise NonFiniteCommand(self.name, np.array([math.nan]))
        return np.array([1e3])  # far outside the ±10 V amplifier range


@pytest.mark.slow
@pytest.mark.parametrize(
    ("mode", "reason"),
    [
        ("nan", StopReason.NON_FINITE_COMMAND),
        ("inf", StopReason.NON_FINITE_COMMAND),
        ("raise", StopReason.CONTROLLER_ERROR),
        ("raise_nonfinite", StopReason.NON_FINITE_COMMAND),
        ("range", StopReason.COMMAND_OUT_OF_RANGE),
    ],
)
def test_misbehaving_controller_gives_safe_stop_and_nothing_bad_on_the_wire(
    tmp_path: Path, mode: str, reason: StopReason
) -> None:
    controller = _BadController(mode, after=100)
    summary, report, device = _quick_run(tmp_path, controller, duration_s=5.0)
    assert summary.stop_reason is reason, summary.stop_detail
    assert summary.commands_sent == 100 and controller.calls == 101
    assert report.rx_resyncs == 0 and report.rx_crc_errors == 0  # no frame was rejected
    _assert_safe_stop(summary, device, 101)
    assert np.max(np.abs(device.u)) <= 10.0


@pytest.mark.slow
def test_out_of_range_can_be_clipped_instead(tmp_path: Path) -> None:
    controller = _BadController("range", after=50, count=3)
    summary, _, device = _quick_run(
        tmp_path, controller, duration_s=0.3, out_of_range=OutOfRange.CLIP
    )
    assert summary.stop_reason is StopReason.COMPLETED
    applied = rows(device, AppliedEvent.COMMAND)
    # The three out-of-range commands arrived clipped to the handshake's range.
    assert np.all(device.u[applied[50:53], 0] == 10.0)
    assert np.max(np.abs(device.u[applied, 0])) == 10.0


@pytest.mark.slow
def test_disconnect_is_a_lost_link_and_the_device_zeroes(tmp_path: Path) -> None:
    controller = build_controller("pendulum-lqg", sample_time_s=0.002)
    summary, report, device = _quick_run(
        tmp_path, controller, FaultInjection(disconnect_at_s=0.3), linger_s=0.6, duration_s=5.0
    )
    assert summary.stop_reason in (StopReason.LINK_LOST, StopReason.RIG_SILENT)
    assert report.faults == ("WATCHDOG",)
    zeroed = rows(device, AppliedEvent.SAFETY_ZERO)
    assert zeroed.size == 1 and np.all(device.u[zeroed[0] :, 0] == 0.0)


@pytest.mark.slow
def test_handshake_refuses_the_wrong_rig(tmp_path: Path) -> None:
    controller = build_controller("pendulum-lqg", sample_time_s=0.002)
    with pytest.raises(HandshakeMismatch) as info:
        _quick_run(tmp_path, controller, duration_s=1.0, expected_rig="tora")
    assert (info.value.field, info.value.expected, info.value.received) == (
        "rig",
        "tora",
        "pendulum",
    )
