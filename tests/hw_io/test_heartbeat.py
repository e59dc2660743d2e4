"""Heartbeats through a real pty: the device declares a silent host lost, the host sees a wedged
device whose samples still flow (``docs/protocol.md``, section 3; :mod:`hw_io.heartbeat`).

The emulator runs in its own process and is always stopped (helpers.emulator). Timing bounds are
the protocol's own timeouts with a margin for scheduling on a shared machine, not performance.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np
import pytest

from frictionlab.controller_registry import build_controller
from hw_io.emulator import AppliedEvent, EmulatorConfig, FaultInjection
from hw_io.errors import DeviceFault
from hw_io.heartbeat import (
    DEVICE_UNRESPONSIVE_TIMEOUT_S,
    HOST_LOST_TIMEOUT_S,
    HeartbeatSchedule,
)
from hw_io.messages import DeviceFlags, FaultCode, FaultReport, SensorSample
from hw_io.realtime import RealtimeSettings, realtime_context
from hw_io.runlog import load_run_log
from hw_io.runner import OutOfRange, RunOptions, StopReason, run
from hw_io.session import RigSession
from hw_io.transport import SerialLink
from tests.hw_io.helpers import emulator, rows

#: Slack for the device's check after its deadline on a loaded machine [s] (it wakes at the
#: deadline itself, not at a sample instant).
SCHEDULING_SLACK_S = 0.1


def _realtime() -> contextlib.AbstractContextManager:
    """SCHED_FIFO for the test's own host loop when permitted (no memory lock, GC as usual)."""
    return realtime_context(RealtimeSettings(fifo_priority=40, freeze_gc=False, lock_memory=False))


def _command_samples(session: RigSession, duration_s: float) -> list[FaultReport]:
    """Answer every sample with a zero command for ``duration_s``; return the fault reports
    (but the refusals of commands sent while disarmed)."""
    faults: list[FaultReport] = []
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        session.link.wait_readable(0.02)
        for frame in session.poll():
            if isinstance(frame.message, SensorSample):
                session.command([0.0], reply_to_seq=frame.seq)
            elif isinstance(frame.message, FaultReport):
                if frame.message.code is not FaultCode.COMMAND_WHILE_DISARMED:
                    faults.append(frame.message)
    return faults


@pytest.mark.slow
def test_host_that_stops_heartbeating_is_lost_although_commands_keep_coming(
    tmp_path: Path,
) -> None:
    device_log = tmp_path / "device.fllog"
    # Upright at rest with zero command stays upright (noise is only in the measurement), so no
    # soft limit interferes; a 0.25 s watchdog (half the host-lost timeout: this test's host is
    # a plain loop of the test process on a shared machine) that the commands keep fed.
    config = EmulatorConfig(
        "pendulum", rate_hz=100.0, watchdog_periods=25.0, x0=(0.0, 0.0, 0.0, 0.0), seed=5,
        applied_log=str(device_log),
    )  # fmt: skip
    with emulator(config) as emu, SerialLink(emu.port) as link, _realtime():
        session = RigSession(link)
        session.handshake()
        session.arm()
        assert _command_samples(session, 0.4) == []
        session.stop_heartbeats()
        faults = _command_samples(session, HOST_LOST_TIMEOUT_S + 0.5)
        assert [f.code for f in faults] == [FaultCode.HOST_LOST]
        assert DeviceFlags.FAULT_LATCHED in faults[0].flags
        # Latched until the host re-arms (arm() heartbeats again first).
        session.arm()
        assert _command_samples(session, 0.2) == []
        sent = session.heartbeats.sent
    device = load_run_log(device_log)
    t = device.t
    beats = rows(device, AppliedEvent.HOST_HEARTBEAT)
    zero = rows(device, AppliedEvent.SAFETY_ZERO)
    assert len(zero) == 1
    t_zero = t[zero[0]]
    last_beat = t[beats[beats < zero[0]][-1]]
    assert HOST_LOST_TIMEOUT_S < t_zero - last_beat <= HOST_LOST_TIMEOUT_S + SCHEDULING_SLACK_S
    # Commands went on arriving and being applied up to the loss: they are no heartbeat, and
    # the watchdog they fed did not trip.
    applied = rows(device, AppliedEvent.COMMAND)
    between = applied[(t[applied] > last_beat) & (t[applied] < t_zero)]
    assert len(between) >= 0.8 * HOST_LOST_TIMEOUT_S * config.rate_hz
    faults_logged = [e.detail["code"] for e in device.events if e.kind == "fault"]
    assert faults_logged == ["HOST_LOST"]
    assert device.u[zero[0], 0] == 0.0 and not int(device.channels["aux.flags"][zero[0]]) & 1
    assert len(beats) <= sent  # every heartbeat the device logged was one the host sent


@pytest.mark.slow
def test_arm_needs_heartbeats_and_a_disarmed_host_loss_is_reported_not_latched() -> None:
    config = EmulatorConfig("pendulum", rate_hz=100.0, x0=(0.0, 0.0, 0.0, 0.0), seed=6)
    with emulator(config) as emu:
        with SerialLink(emu.port) as link:
            silent = RigSession(link, heartbeat_interval_s=None)
            silent.handshake()
            with pytest.raises(DeviceFault) as refused:
                silent.arm(timeout_s=0.5)
            assert refused.value.code == "HOST_LOST"
        with SerialLink(emu.port) as link, _realtime():
            session = RigSession(link)
            session.handshake()
            deadline = time.monotonic() + 0.3
            while time.monotonic() < deadline:  # heartbeating while disarmed, by polling
                session.link.wait_readable(0.02)
                session.poll()
            assert session.heartbeats.sent >= 2 and session.heartbeats.answered >= 1
            session.stop_heartbeats()
            reports: list[FaultReport] = []
            samples: list[SensorSample] = []
            deadline = time.monotonic() + HOST_LOST_TIMEOUT_S + 0.4
            while time.monotonic() < deadline:
                session.link.wait_readable(0.02)
                for frame in session.poll():
                    if isinstance(frame.message, FaultReport):
                        reports.append(frame.message)
                    elif isinstance(frame.message, SensorSample) and reports:
                        samples.append(frame.message)
            assert [r.code for r in reports] == [FaultCode.HOST_LOST]
            assert reports[0].value > HOST_LOST_TIMEOUT_S
            assert DeviceFlags.FAULT_LATCHED not in reports[0].flags
            assert samples and all(s.flags == DeviceFlags.NONE for s in samples)
            session.arm()  # a host that heartbeats again arms at once
    assert emu.report is not None and emu.report.faults == ()


@pytest.mark.slow
def test_wedged_device_with_samples_still_flowing_stops_the_host(tmp_path: Path) -> None:
    rate_hz = 100.0
    host_log = tmp_path / "host.fllog"
    device_log = tmp_path / "device.fllog"
    wedge_at_s = 0.5
    config = EmulatorConfig(
        "pendulum", rate_hz=rate_hz, watchdog_periods=5.0, x0=(0.0, 0.0, 0.0, 0.0), seed=7,
        applied_log=str(device_log), faults=FaultInjection(wedge_at_s=wedge_at_s, wedge_s=2.0),
    )  # fmt: skip
    controller = build_controller("pendulum-lqg", sample_time_s=1.0 / rate_hz)
    with emulator(config) as emu:
        summary = run(
            controller,
            emu.port,
            # The wedged device holds the last command while the pendulum moves on: clip what
            # the controller answers to that instead of stopping for it.
            RunOptions(
                duration_s=5.0,
                silence_timeout_s=0.3,
                log_path=str(host_log),
                out_of_range=OutOfRange.CLIP,
            ),
        )
    assert summary.stop_reason is StopReason.DEVICE_UNRESPONSIVE, summary.stop_detail
    assert "still arrive" in summary.stop_detail
    assert summary.faults == ()  # the device reported nothing: it was wedged
    # Stopped after the heartbeat timeout, not at the end of the run. The wedge starts at the
    # device's arm; the host's clock starts ~0.4 periods later.
    limit = wedge_at_s + DEVICE_UNRESPONSIVE_TIMEOUT_S + 0.2 + SCHEDULING_SLACK_S
    assert wedge_at_s + DEVICE_UNRESPONSIVE_TIMEOUT_S - 0.2 < summary.duration_s < limit
    host = load_run_log(host_log)
    # Samples kept arriving during the wedge: the host used them up to its stop.
    during = host.t[host.t > wedge_at_s + 0.05]
    assert len(during) >= 0.8 * (summary.duration_s - wedge_at_s - 0.05) * rate_hz
    assert summary.heartbeats_sent > summary.heartbeats_answered > 0
    device = load_run_log(device_log)
    applied = rows(device, AppliedEvent.COMMAND)
    t_arm = device.t[rows(device, AppliedEvent.ARM)[0]]
    wedged = (device.t[applied] > t_arm + wedge_at_s + 0.02) & (
        device.t[applied] < t_arm + wedge_at_s + 2.0
    )
    assert not np.any(wedged)  # the wedged firmware applied none of the host's commands


def test_schedule_takes_the_shorter_of_its_own_and_an_announced_interval() -> None:
    hb = HeartbeatSchedule(0.1)
    hb.start(0)
    hb.on_sent(0)  # next due at 100 ms
    hb.set_interval(0.03)  # a device asking for more: due at 30 ms, then every 30 ms
    assert (hb.interval_ns, hb.due(29_999_999), hb.due(30_000_000)) == (30_000_000, False, True)
    hb.set_interval(1.0)  # asking for less changes nothing
    assert hb.interval_ns == 30_000_000
    none = HeartbeatSchedule(None)
    none.set_interval(0.03)  # a session without heartbeats stays without
    assert none.interval_ns is None
    with pytest.raises(ValueError, match=r"interval_s must be a finite period > 0 s; got 0\.0"):
        hb.set_interval(0.0)


@pytest.mark.slow
def test_both_sides_honour_the_heartbeat_values_announced_in_the_hello(tmp_path: Path) -> None:
    """A device announcing 40 ms / 0.2 s (not the 0.1 s / 0.5 s defaults) gets heartbeats
    every 40 ms and loses a silent host after 0.2 s."""
    device_log = tmp_path / "device.fllog"
    config = EmulatorConfig(
        "pendulum", rate_hz=100.0, watchdog_periods=25.0, x0=(0.0, 0.0, 0.0, 0.0), seed=5,
        applied_log=str(device_log), heartbeat_interval_s=0.04, host_lost_timeout_s=0.2,
    )  # fmt: skip
    with emulator(config) as emu, SerialLink(emu.port) as link, _realtime():
        session = RigSession(link)
        hello = session.handshake()
        assert hello.heartbeat_interval_s == pytest.approx(0.04)  # µs on the wire
        assert hello.host_lost_timeout_s == pytest.approx(0.2)
        session.arm()
        assert _command_samples(session, 0.5) == []
        session.stop_heartbeats()
        faults = _command_samples(session, 0.2 + 0.4)
        assert [f.code for f in faults] == [FaultCode.HOST_LOST]
    device = load_run_log(device_log)
    t = device.t
    beats = rows(device, AppliedEvent.HOST_HEARTBEAT)
    (zero,) = rows(device, AppliedEvent.SAFETY_ZERO)
    armed_beats = t[beats[(t[beats] > t[rows(device, AppliedEvent.ARM)[0]]) & (beats < zero)]]
    # The host heartbeated at the announced period (a median: robust to a late poll).
    assert np.median(np.diff(armed_beats)) == pytest.approx(0.04, abs=0.01)
    # The device lost the host after its announced timeout, not the 0.5 s default.
    silent_s = t[zero] - armed_beats[-1]
    assert 0.2 < silent_s <= 0.2 + SCHEDULING_SLACK_S < HOST_LOST_TIMEOUT_S
    with pytest.raises(ValueError, match="host_lost_timeout_s must be finite and in \\[2 x"):
        EmulatorConfig("pendulum", heartbeat_interval_s=0.1, host_lost_timeout_s=0.15)
