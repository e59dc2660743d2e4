"""The device-side safety state machine (watchdog, soft limits, arming), without real time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hw_io.device_safety import DeviceSafety, SoftLimit
from hw_io.messages import DeviceFlags, FaultCode

LIMITS = (SoftLimit(0, "alpha", -0.26, 0.26), SoftLimit(2, "x", -0.5, 0.5))
UPRIGHT = np.zeros(4)


def _safety() -> DeviceSafety:
    return DeviceSafety(
        np.array([-10.0]), np.array([10.0]), watchdog_timeout_s=0.006, soft_limits=LIMITS
    )


def test_commands_refused_until_armed_then_applied_and_clipped() -> None:
    s = _safety()
    report = s.on_command(0.0, (1.0,))
    assert report is not None and report.code is FaultCode.COMMAND_WHILE_DISARMED
    assert s.u.tolist() == [0.0] and s.latched is None
    assert s.on_arm(0.0, UPRIGHT) is None and s.flags == DeviceFlags.ARMED
    assert s.on_command(0.001, (3.0,)) is None and s.u.tolist() == [3.0]
    assert s.on_command(0.002, (25.0,)) is None
    assert s.u.tolist() == [10.0] and DeviceFlags.SATURATED in s.flags
    report = s.on_command(0.003, (1.0, 2.0))
    assert report is not None and report.code is FaultCode.BAD_COMMAND
    assert s.u.tolist() == [10.0]  # a malformed command changes nothing


def test_watchdog_trips_after_timeout_and_latches_until_rearm() -> None:
    s = _safety()
    s.on_arm(0.0, UPRIGHT)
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
    assert s.on_arm(0.02, UPRIGHT) is None and s.latched is None and s.flags == DeviceFlags.ARMED


def test_first_command_gets_the_arm_grace() -> None:
    s = _safety()
    s.on_arm(1.0, UPRIGHT)
    assert s.watchdog_deadline() == pytest.approx(1.25)
    assert s.check(1.2, UPRIGHT) is None
    assert s.check(1.26, UPRIGHT).code is FaultCode.WATCHDOG
    assert math.isinf(s.watchdog_deadline())


def test_soft_limit_estops_while_armed_and_blocks_arming() -> None:
    s = _safety()
    s.on_arm(0.0, UPRIGHT)
    s.on_command(0.001, (5.0,))
    beyond = np.array([0.0, 0.0, 0.51, 0.0])
    report = s.check(0.002, beyond)
    assert report is not None and report.code is FaultCode.SOFT_LIMIT
    assert (report.channel, report.value) == (1, pytest.approx(0.51))
    assert s.u.tolist() == [0.0] and DeviceFlags.ESTOP in s.flags
    assert s.on_arm(0.003, beyond).code is FaultCode.SOFT_LIMIT and not s.armed
    # Disarmed and at rest beyond the limit (pendulum lying on its stop): no new reports.
    assert s.check(0.004, np.array([0.3, 0.0, 0.0, 0.0])) is None


def test_estop_and_disarm() -> None:
    s = _safety()
    s.on_arm(0.0, UPRIGHT)
    s.on_command(0.001, (1.0,))
    s.on_disarm()
    assert s.u.tolist() == [0.0] and s.latched is None and not s.armed
    s.on_arm(0.002, UPRIGHT)
    report = s.on_estop()
    assert report.code is FaultCode.ESTOP_REQUESTED and DeviceFlags.ESTOP in report.flags


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(ValueError, match="watchdog_timeout_s"):
        DeviceSafety(np.zeros(1), np.ones(1), watchdog_timeout_s=0.0)
    with pytest.raises(ValueError, match="lo <= hi"):
        DeviceSafety(np.ones(1), np.zeros(1), watchdog_timeout_s=0.01)
    with pytest.raises(ValueError, match="arm_grace_s"):
        DeviceSafety(np.zeros(1), np.ones(1), watchdog_timeout_s=0.5, arm_grace_s=0.1)
