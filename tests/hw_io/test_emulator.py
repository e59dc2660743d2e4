"""The emulator as firmware, seen through the protocol over a real pty (no controller)."""

from __future__ import annotations

import numpy as np
import pytest

from hw_io.emulator import EmulatorConfig, FaultInjection
from hw_io.messages import (
    ActuatorCommand,
    DeviceFlags,
    FaultCode,
    FaultReport,
    SensorSample,
)
from hw_io.session import RigSession
from hw_io.transport import SerialLink
from tests.hw_io.helpers import emulator

plants = pytest.importorskip("plants", reason="the emulator needs the plants package")


def _collect(session: RigSession, n_samples: int, timeout_s: float = 10.0) -> list:
    frames = []
    count = 0

    def enough(frame) -> bool:
        nonlocal count
        frames.append(frame)
        count += isinstance(frame.message, SensorSample)
        return count >= n_samples

    session.wait_for(enough, timeout_s=timeout_s, what=f"{n_samples} samples")
    return frames


def test_handshake_describes_the_rig_and_samples_are_spaced_by_the_period() -> None:
    rig = plants.get_rig("pendulum")
    with emulator(EmulatorConfig("pendulum", rate_hz=250.0, watchdog_periods=4.0)) as emu:
        with SerialLink(emu.port) as link:
            session = RigSession(link)
            hello = session.handshake(expected_rig="pendulum")
            frames = _collect(session, 100)
    assert hello.sample_rate_hz == 250.0 and hello.watchdog_timeout_s == pytest.approx(0.016)
    assert [c.name for c in hello.sensors] == list(rig.output_names)
    assert [c.unit for c in hello.sensors] == list(rig.output_units)
    (act,) = hello.actuators
    assert (act.name, act.unit, act.lo, act.hi) == ("u", "V", -10.0, 10.0)
    stamps = np.array([f.timestamp_us for f in frames if isinstance(f.message, SensorSample)])
    assert np.median(np.diff(stamps)) == pytest.approx(4000, rel=0.05)  # device clock, µs
    samples = [f.message for f in frames if isinstance(f.message, SensorSample)]
    assert all(s.flags == DeviceFlags.NONE for s in samples)  # disarmed at power-up
    assert all(len(s.values) == 3 for s in samples)


def test_commands_refused_while_disarmed_and_watchdog_latches_after_arm_grace() -> None:
    with emulator(EmulatorConfig("pendulum", rate_hz=200.0)) as emu:
        with SerialLink(emu.port) as link:
            session = RigSession(link)
            session.handshake()
            session.send(ActuatorCommand(0, (1.0,)))
            refused = session.wait_for(
                lambda f: isinstance(f.message, FaultReport), timeout_s=2.0, what="refusal"
            )
            assert refused.message.code is FaultCode.COMMAND_WHILE_DISARMED
            session.arm()
            # No command after arming: the arm grace (0.25 s) runs out.
            tripped = session.wait_for(
                lambda f: isinstance(f.message, FaultReport), timeout_s=2.0, what="watchdog"
            )
            assert tripped.message.code is FaultCode.WATCHDOG
            latched = session.wait_for(
                lambda f: isinstance(f.message, SensorSample), timeout_s=1.0, what="sample"
            )
            assert DeviceFlags.FAULT_LATCHED in latched.message.flags
            assert DeviceFlags.ARMED not in latched.message.flags
            session.arm()  # re-arming clears the latch
            assert session.arm().message.flags == DeviceFlags.ARMED


def test_injected_latency_and_drops_are_seen_by_the_host() -> None:
    faults = FaultInjection(latency_s=0.005, drop_rate=0.1)
    with emulator(EmulatorConfig("pendulum", rate_hz=500.0, seed=4, faults=faults)) as emu:
        with SerialLink(emu.port) as link:
            session = RigSession(link)
            session.handshake(timeout_s=5.0)
            rtts = []
            while len(rtts) < 20:
                try:
                    rtts.append(session.time_sync(timeout_s=0.1).round_trip_s)
                except Exception:  # a dropped request or reply
                    continue
            _collect(session, 500)
            stats = session.stats
    assert min(rtts) >= 0.005  # every reply waited for the injected latency
    lost = stats.seq_gaps / (stats.seq_gaps + stats.frames_ok)
    assert 0.05 < lost < 0.2  # about the 10 % drop rate


def test_arming_beyond_a_soft_limit_is_refused() -> None:
    from hw_io.errors import DeviceFault

    # 17° off upright: beyond the ±15° limit, held there until the arm attempt.
    config = EmulatorConfig("pendulum", rate_hz=200.0, x0=(np.deg2rad(17.0), 0.0, 0.0, 0.0))
    with emulator(config) as emu:
        with SerialLink(emu.port) as link:
            session = RigSession(link)
            session.handshake()
            with pytest.raises(DeviceFault) as info:
                session.arm(timeout_s=2.0)
    assert info.value.code == "SOFT_LIMIT"
    assert info.value.value == pytest.approx(np.deg2rad(17.0), rel=1e-6)
