"""End to end through a real pty and pyserial: the emulated pendulum balanced in real time.

The emulator runs in its own process (:class:`hw_io.emulator.EmulatorProcess`) behind a fresh
pseudo-terminal; the runner opens the pty with pyserial. The device-side log tells what the
"hardware" really did; the host-side log what the host saw and sent.

The watchdog here is 125 periods (0.25 s), not the default 3: these tests check balancing and
logging, and a shared (virtualised, overcommitted) CI machine can stall a process for tens of
milliseconds; the watchdog's own behaviour is tested in ``test_link_safety.py`` and
``test_device_safety.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frictionlab.controller_registry import build_controller
from hw_io.emulator import AppliedEvent, EmulatorConfig, FaultInjection
from hw_io.runlog import load_run_log
from hw_io.runner import RunOptions, StopReason, run
from tests.hw_io.helpers import emulator, rows, samples_by_seq

RATE_HZ = 500.0
ALPHA_LIMIT_RAD = np.deg2rad(15.0)


def _balance(tmp_path: Path, controller_name: str, duration_s: float, **faults: float) -> tuple:
    config = EmulatorConfig(
        "pendulum",
        rate_hz=RATE_HZ,
        watchdog_periods=125.0,
        x0=(0.03, 0.0, 0.0, 0.0),  # 1.7° off upright: it falls without control
        seed=11,
        applied_log=str(tmp_path / "device.fllog"),
        faults=FaultInjection(**faults),
    )
    controller = build_controller(controller_name, sample_time_s=1.0 / RATE_HZ)
    with emulator(config) as emu:
        summary = run(
            controller,
            emu.port,
            RunOptions(
                duration_s=duration_s,
                log_path=str(tmp_path / "host.fllog"),
                silence_timeout_s=0.5,
                config={"test": controller_name},
            ),
        )
    return (
        summary,
        emu.report,
        load_run_log(tmp_path / "host.fllog"),
        load_run_log(tmp_path / "device.fllog"),
    )


def _check_balanced_and_logged(summary, report, host, device, duration_s: float) -> None:
    assert summary.stop_reason is StopReason.COMPLETED, summary.stop_detail
    assert summary.faults == () and report.faults == ()
    # The host log holds every sample the controller processed, in order, complete.
    assert host.complete and host.summary["samples"] == summary.samples
    assert host.data.shape[0] == summary.samples
    seq = host.channels["aux.seq"].astype(int)
    assert np.all(np.diff(seq) >= 1)
    assert summary.samples >= 0.8 * duration_s * RATE_HZ
    # Each tick's own timing (wake-up lateness, read, update + write) is logged beside it.
    timing = np.stack([host.channels[f"aux.{c}"] for c in ("lateness", "read", "work")])
    assert np.all(np.isfinite(timing)) and np.all(timing >= 0) and np.all(timing[2] > 0)
    # ... with why it took that long: CPU time and run-queue wait (disjoint) fit in the tick's
    # wall time from its wake-up to its end (1 µs slack for clock granularity), and the end
    # after the deadline is no earlier than the parts before it.
    ch = host.channels
    assert np.all(ch["aux.cpu"] > 0) and np.all(ch["aux.run_delay"] >= 0)
    assert np.all(ch["aux.end"] >= timing.sum(axis=0) - 1e-9)
    awake = ch["aux.end"] - ch["aux.lateness"]
    assert np.all(ch["aux.cpu"] + ch["aux.run_delay"] <= awake + 1e-6)
    for name in ("page_faults", "preemptions", "sleeps"):
        counts = ch[f"aux.{name}"]
        assert np.all(counts >= 0) and np.all(counts == np.round(counts))
    # Log chunks are written between ticks, never inside one; each write's time is logged.
    assert np.count_nonzero(ch["aux.log_io"]) >= summary.samples // 256
    # Each logged sample is exactly what the device measured and sent (float32 on the wire).
    sent = samples_by_seq(device)
    for k in range(0, len(seq), 7):
        np.testing.assert_array_equal(host.y[k], sent[seq[k]].astype(np.float32))
    # Every command the host sent was applied by the device (plus the final zero).
    applied = rows(device, AppliedEvent.COMMAND)
    assert applied.size == summary.commands_sent + 1
    assert device.u[applied[-1], 0] == 0.0
    # The rig really balanced: the true state stayed far inside the soft limits.
    armed_from = device.t[rows(device, AppliedEvent.ARM)[0]]
    x = device.x[device.t >= armed_from]
    assert np.max(np.abs(x[:, 0])) < 0.5 * ALPHA_LIMIT_RAD
    assert np.max(np.abs(x[:, 2])) < 0.25
    # The last second of control (the emulator puts the rig back at x0 after the disarm).
    disarmed_at = device.t[rows(device, AppliedEvent.DISARM)[0]]
    last_second = (device.t >= disarmed_at - 1.0) & (device.t < disarmed_at)
    assert np.max(np.abs(device.x[last_second, 0])) < 0.01


@pytest.mark.slow
def test_pendulum_balanced_10_s_at_500_hz_by_lqg_over_the_pty(tmp_path: Path) -> None:
    duration_s = 10.0
    summary, report, host, device = _balance(tmp_path, "pendulum-lqg", duration_s)
    _check_balanced_and_logged(summary, report, host, device, duration_s)
    assert summary.crc_errors == 0 and summary.seq_gaps == 0
    assert host.config["test"] == "pendulum-lqg" and host.handshake["rig"] == "pendulum"
    stop = host.events[-1]
    assert (stop.kind, stop.detail) == (
        "stop",
        {"reason": "completed", "detail": "duration reached"},
    )


@pytest.mark.slow
def test_pendulum_balanced_by_mpc_over_the_pty(tmp_path: Path) -> None:
    pytest.importorskip("mpc", reason="mpc package not installed")
    duration_s = 4.0
    summary, report, host, device = _balance(tmp_path, "pendulum-mpc", duration_s)
    _check_balanced_and_logged(summary, report, host, device, duration_s)


@pytest.mark.slow
def test_corrupted_link_never_delivers_a_corrupted_sample(tmp_path: Path) -> None:
    duration_s = 3.0
    summary, report, host, device = _balance(
        tmp_path, "pendulum-lqg", duration_s, corrupt_rate=1e-3
    )
    assert summary.stop_reason is StopReason.COMPLETED, summary.stop_detail
    # ~25-byte frames at 1e-3 per byte: a few percent of the frames were hit, both ways.
    assert summary.crc_errors + summary.resyncs > 10 and report.rx_resyncs > 10
    assert summary.seq_gaps > 0
    sent = samples_by_seq(device)
    seq = host.channels["aux.seq"].astype(int)
    for k in range(len(seq)):  # every sample the controller used is exactly what was sent
        np.testing.assert_array_equal(host.y[k], sent[seq[k]].astype(np.float32))
    assert np.max(np.abs(device.x[:, 0])) < 0.5 * ALPHA_LIMIT_RAD
