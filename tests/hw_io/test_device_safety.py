"""The device-side safety state machine (watchdog, soft limits, arming), without real time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hw_io.device_safety import DeviceSafety, SoftLimit
from hw_io.messages import DeviceFlags, FaultCode, FaultReport

LIMITS = (SoftLimit(0, "alpha", -0.26, 0.26), SoftLimit(2, "x", -0.5, 0.5))
UPRIGHT = np.zeros(4)


def _safety() -> DeviceSafety:
    return DeviceSafety(
        np.array([-10.0]), np.array([10.0]), watchdog_timeout_s=0.006, soft_limits=LIMITS
    )


def _arm(s: DeviceSafety, t: float, x: np.ndarray) -> FaultReport | None:
    """Arm as the host does: a heartbeat, then Arm."""
    s.on_heartbeat(t)
    return s.on_arm(t, x)


def test_commands_refused_until_armed_then_applied_and_clipped() -> None:
    s = _safety()
    report = s.on_command(0.0, (1.0,))
    assert report is not None and report.code is FaultCode.COMMAND_WHILE_DISARMED
    assert s.u.tolist() == [0.0] and s.latched is None
    assert _arm(s, 0.0, UPRIGHT) is None and s.flags == DeviceFlags.ARMED
    assert s.on_command(0.001, (3.0,)) is None and s.u.tolist() == [3.0]
    assert s.on_command(0.002, (25.0,)) is None
    assert s.u.tolist() == [10.0] and DeviceFlags.SATURATED in s.flags
    report = s.on_command(0.003, (1.0, 2.0))
    assert report is not None and report.code is FaultCode.BAD_COMMAND
    assert s.u.tolist() == [10.0]  # a malformed command changes nothing


def test_watchdog_trips_after_timeout_and_latches_until_rearm() -> None:
    s = _safety()
    _arm(s, 0.0, UPRIGHT)
    s.on_command(0.010, (2.0,))
    assert s.watchdog_deadline() == pytest.approx(0.016)
    assert s.check(0.016, UPRIGHT) is None  # exactly at the deadline: not yet
    report = s.check(0.0161, UPRIGHT)
    assert report is not None and report.code is FaultCode.WATCHDOG
    assert report.value == pytest.approx(0.0061)
    assert s.u.tolist() == [0.0] and not s.armed and s.latched is FaultCode.WATCHDOG
    # Latched: commands are refused, the actuator stays at zero ...
    assert s.on_command(0.017, (2.0,)) is not None and s.u.tolist() == [0.0]
    assert DeviceFlags.FAULT_LATCHED in s.flags
    # ... until the host re-arms.
    assert _arm(s, 0.02, UPRIGHT) is None and s.latched is None and s.flags == DeviceFlags.ARMED


def test_first_command_gets_the_arm_grace() -> None:
    s = _safety()
    _arm(s, 1.0, UPRIGHT)
    assert s.watchdog_deadline() == pytest.approx(1.25)
    assert s.check(1.2, UPRIGHT) is None
    assert s.check(1.26, UPRIGHT).code is FaultCode.WATCHDOG
    assert math.isinf(s.watchdog_deadline())


def test_soft_limit_estops_while_armed_and_blocks_arming() -> None:
    s = _safety()
    _arm(s, 0.0, UPRIGHT)
    s.on_command(0.001, (5.0,))
    beyond = np.array([0.0, 0.0, 0.51, 0.0])
    report = s.check(0.002, beyond)
    assert report is not None and report.code is FaultCode.SOFT_LIMIT
    assert (report.channel, report.value) == (1, pytest.approx(0.51))
    assert s.u.tolist() == [0.0] and DeviceFlags.ESTOP in s.flags
    assert _arm(s, 0.003, beyond).code is FaultCode.SOFT_LIMIT and not s.armed
    # Disarmed and at rest beyond the limit (pendulum lying on its stop): no new reports.
    assert s.check(0.004, np.array([0.3, 0.0, 0.0, 0.0])) is None


def test_estop_and_disarm() -> None:
    s = _safety()
    _arm(s, 0.0, UPRIGHT)
    s.on_command(0.001, (1.0,))
    s.on_disarm()
    assert s.u.tolist() == [0.0] and s.latched is None and not s.armed
    _arm(s, 0.002, UPRIGHT)
    report = s.on_estop()
    assert report.code is FaultCode.ESTOP_REQUESTED and DeviceFlags.ESTOP in report.flags


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(ValueError, match="watchdog_timeout_s"):
        DeviceSafety(np.zeros(1), np.ones(1), watchdog_timeout_s=0.0)
    with pytest.raises(ValueError, match="lo <= hi"):
        DeviceSafety(np.ones(1), np.zeros(1), watchdog_timeout_s=0.01)
    with pytest.raises(ValueError, match="arm_grace_s"):
        DeviceSafety(np.zeros(1), np.ones(1), watchdog_timeout_s=0.5, arm_grace_s=0.1)


def test_arm_needs_a_live_host_heartbeat() -> None:
    s = _safety()
    report = s.on_arm(0.0, UPRIGHT)  # no heartbeat ever: refused, nothing latched
    assert report is not None and report.code is FaultCode.HOST_LOST and math.isinf(report.value)
    assert not s.armed and s.latched is None
    s.on_heartbeat(1.0)
    report = s.on_arm(1.6, UPRIGHT)  # the last heartbeat is 0.6 s old (> 0.5 s)
    assert report is not None and report.code is FaultCode.HOST_LOST
    assert report.value == pytest.approx(0.6) and not s.armed
    s.on_heartbeat(1.7)
    assert s.on_arm(1.7, UPRIGHT) is None and s.armed


def test_host_lost_while_armed_even_with_commands_flowing() -> None:
    s = _safety()
    _arm(s, 0.0, UPRIGHT)
    for k in range(1, 200):  # commands every 3 ms, well inside the 6 ms watchdog
        t = k * 0.003
        if t > s.host_deadline():
            break
        assert s.on_command(t, (1.0,)) is None
        assert s.check(t, UPRIGHT) is None
    # Commands kept the watchdog fed (its deadline is later); the heartbeat deadline comes first.
    assert s.watchdog_deadline() > s.host_deadline() == pytest.approx(0.5) == s.next_deadline()
    report = s.check(0.5001, UPRIGHT)
    assert report is not None and report.code is FaultCode.HOST_LOST
    assert report.value == pytest.approx(0.5001)
    assert s.u.tolist() == [0.0] and not s.armed and s.latched is FaultCode.HOST_LOST
    assert s.check(0.6, UPRIGHT) is None  # reported once, supervision off until a heartbeat
    assert math.isinf(s.host_deadline())
    assert _arm(s, 0.7, UPRIGHT) is None and s.latched is None  # a live host re-arms


def test_host_lost_while_disarmed_is_reported_not_latched() -> None:
    s = _safety()
    assert s.check(100.0, UPRIGHT) is None  # never heard a host: nothing to lose
    s.on_heartbeat(0.0)
    s.on_heartbeat(0.4)
    assert s.check(0.9, UPRIGHT) is None  # exactly at the deadline: not yet
    report = s.check(0.9001, UPRIGHT)
    assert report is not None and report.code is FaultCode.HOST_LOST and not s.armed
    assert report.value == pytest.approx(0.5001) and s.latched is None
    assert s.check(2.0, UPRIGHT) is None  # once per loss
