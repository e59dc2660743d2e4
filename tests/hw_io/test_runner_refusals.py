"""What :func:`hw_io.run` refuses before it arms a rig, and what it says when a rig refuses.

- ``RunOptions.out_of_range`` as a string is the enum it names (``"stop"`` stops at the link,
  never clips); any other value is refused naming the option.
- A loop too slow to feed the device's command watchdog (6 ms: the emulator's 3 periods at
  500 Hz) is refused after the handshake, before arming: the device never sees an Arm.
- A wrong ``controller`` is a ``TypeError`` naming it, before the link is touched.
- A ``SOFT_LIMIT`` (arm refused, or an e-stop during the run) is told as the state, its value
  and its range; the emulator holds the rig at its start state after a disarm (default), or
  lets it fall as a real one (``hold_after_disarm=False``), then refuses the next arm.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from frictionlab.cli import main
from hw_io.emulator import AppliedEvent, EmulatorConfig
from hw_io.errors import DeviceFault, WatchdogTooShort
from hw_io.messages import DeviceFlags, Hello
from hw_io.runlog import load_run_log
from hw_io.runner import (
    WATCHDOG_MARGIN_PERIODS,
    OutOfRange,
    RunOptions,
    StopReason,
    check_watchdog_margin,
    run,
)
from hw_io.session import RigSession
from hw_io.soft_limits import rig_soft_limits
from hw_io.transport import SerialLink
from tests.hw_io.helpers import emulator, rows

#: plants.CartPendulumParams.angle_limit_rad (15°), the pendulum's soft limit 0 ("alpha").
ALPHA_LIMIT_RAD = math.radians(15.0)


class _Constant:
    """A controller commanding a constant voltage."""

    def __init__(self, u: float, sample_time: float = 0.002) -> None:
        self.u = u
        self.sample_time = sample_time

    def reset(self) -> None:
        pass

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.array([self.u])


# ----------------------------------------------------------------------------- out_of_range
@pytest.mark.parametrize(
    ("given", "expected"),
    [("stop", OutOfRange.STOP), ("clip", OutOfRange.CLIP), (OutOfRange.CLIP, OutOfRange.CLIP)],
)
def test_out_of_range_names_are_the_enum(given: object, expected: OutOfRange) -> None:
    assert RunOptions(out_of_range=given).out_of_range is expected  # type: ignore[arg-type]


@pytest.mark.parametrize("given", ["bogus", "STOP", "", None, 0, True])
def test_other_out_of_range_values_are_refused_naming_the_option(given: object) -> None:
    with pytest.raises(ValueError) as info:
        RunOptions(out_of_range=given)  # type: ignore[arg-type]
    assert str(info.value) == (
        f"out_of_range: expected 'stop' or 'clip' (or hw_io.OutOfRange); got {given!r}"
    )


def test_other_option_types_are_refused_naming_the_option() -> None:
    with pytest.raises(TypeError, match=r"^realtime: expected a hw_io.RealtimeSettings; got"):
        RunOptions(realtime={"fifo_priority": None})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^config: expected a mapping; got"):
        RunOptions(config=[("a", 1)])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^faults: expected a hw_io.FaultInjection; got"):
        EmulatorConfig("pendulum", faults={"drop_rate": 0.1})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^hold_after_disarm: expected a bool; got 'no'"):
        EmulatorConfig("pendulum", hold_after_disarm="no")  # type: ignore[arg-type]


@pytest.mark.slow
def test_out_of_range_stop_as_a_string_stops_at_the_link_and_logs_it(tmp_path: Path) -> None:
    # 50 V against the ±10 V amplifier: "stop" must stop at the first tick, with nothing sent
    # (a clip would send 10 V and run on until the pendulum hit its soft limit).
    log_path = tmp_path / "host.fllog"
    device_log = tmp_path / "device.fllog"
    config = EmulatorConfig(
        "pendulum", x0=(0.0, 0.0, 0.0, 0.0), sensors=False, seed=1, applied_log=str(device_log)
    )
    opts = RunOptions(duration_s=0.5, out_of_range="stop", log_path=str(log_path))  # type: ignore[arg-type]
    with emulator(config) as emu:
        summary = run(_Constant(50.0), emu.port, opts)
    assert summary.stop_reason is StopReason.COMMAND_OUT_OF_RANGE
    assert summary.commands_sent == 0
    assert summary.stop_detail == "_Constant commanded [50.0] outside [[-10.0], [10.0]]"
    # The device applied only the safe stop's zero command.
    device = load_run_log(device_log)
    assert device.u[rows(device, AppliedEvent.COMMAND), 0].tolist() == [0.0]
    assert load_run_log(log_path).config["out_of_range"] == "stop"


# ----------------------------------------------------------------------------- watchdog
def _hello(watchdog_timeout_s: float) -> Hello:
    return Hello(1, 0, "pendulum", 500.0, watchdog_timeout_s, (), ())


def test_watchdog_margin_is_two_loop_periods() -> None:
    assert WATCHDOG_MARGIN_PERIODS == 2.0
    check_watchdog_margin(_hello(0.006), 0.003)  # 2 x 3 ms = 6 ms: just enough
    check_watchdog_margin(_hello(40_000 * 1e-6), 1 / 50)  # the Hello's whole microseconds
    with pytest.raises(WatchdogTooShort) as info:
        check_watchdog_margin(_hello(0.006), 0.0031)
    err = info.value
    assert (err.rig, err.period_s, err.watchdog_timeout_s, err.margin_periods) == (
        "pendulum", 0.0031, 0.006, 2.0,
    )  # fmt: skip
    assert isinstance(err, ValueError)  # a bad rate, as the sample-time mismatch is


@pytest.mark.slow
def test_a_loop_too_slow_for_the_watchdog_is_refused_before_arming(tmp_path: Path) -> None:
    config = EmulatorConfig("pendulum", x0=(0.0, 0.0, 0.0, 0.0), seed=2)
    log_path = tmp_path / "host.fllog"
    with emulator(config) as emu:
        with pytest.raises(WatchdogTooShort) as info:
            run(_Constant(0.0, 0.01), emu.port, RunOptions(duration_s=1.0, log_path=str(log_path)))
    message = str(info.value)
    # 500 Hz x 3 periods = 6 ms; 2 periods of 10 ms do not fit: at least 2 / 6 ms = 333 Hz.
    assert message.startswith(
        "loop period 10 ms (100 Hz) is too long for the device's command watchdog of 6 ms "
        "(rig 'pendulum'): the watchdog must cover 2 loop periods"
    ), message
    assert "the loop must run at >= 333.333 Hz" in message and "Nothing was armed." in message
    assert emu.report is not None
    assert emu.report.faults == () and emu.report.commands_applied == 0  # no WATCHDOG trip
    assert not log_path.exists()  # refused before the run log was opened


@pytest.mark.slow
def test_cli_run_too_slow_for_the_watchdog_names_rate_hz(
    capsys: pytest.CaptureFixture[str],
) -> None:
    config = EmulatorConfig("pendulum", x0=(0.0, 0.0, 0.0, 0.0), seed=2)
    with emulator(config) as emu:
        argv = ["run", "pendulum", "--port", emu.port, "--controller", "pendulum-lqg"]
        code = main([*argv, "--rate-hz", "100", "--duration-s", "1", "--no-mlock"])
    assert code != 0
    err = capsys.readouterr().err
    assert "command watchdog of 6 ms" in err and "frictionlab run --rate-hz" in err, err
    assert emu.report is not None and emu.report.faults == ()


# ----------------------------------------------------------------------------- controller
@pytest.mark.parametrize(
    ("controller", "missing"),
    [(None, "NoneType has no method reset()"), (object(), "object has no method reset()")],
)
def test_a_non_controller_is_refused_before_the_link_is_touched(
    controller: object, missing: str
) -> None:
    # An unusable link object: touching it would fail with another error.
    with pytest.raises(TypeError) as info:
        run(controller, object())  # type: ignore[arg-type]
    assert str(info.value) == (
        "controller: expected an object following the controllers.Controller protocol "
        f"(sample_time [s], reset(), step(t, y)); {missing}"
    )


def test_a_bad_sample_time_or_options_are_refused_before_the_link_is_touched() -> None:
    with pytest.raises(ValueError, match=r"^controller: _Constant.sample_time must be a finite"):
        run(_Constant(0.0, -1.0), object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"_Constant.sample_time must be a number of seconds"):
        run(_Constant(0.0, "2 ms"), object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^options: expected a hw_io.RunOptions or None; got dict"):
        run(_Constant(0.0), object(), {"duration_s": 1.0})  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- soft limits
def test_the_hosts_soft_limit_table_is_the_emulators() -> None:
    table = rig_soft_limits("pendulum")
    assert table is not None
    assert [(s.state_name, s.state_index, s.unit) for s in table] == [
        ("alpha", 0, "rad"), ("x", 2, "m"),
    ]  # fmt: skip
    assert table[0].hi == pytest.approx(ALPHA_LIMIT_RAD, rel=1e-12)
    assert rig_soft_limits("someone-elses-rig") is None


def _arm_then_disarm(session: RigSession) -> np.ndarray:
    """Arm (the rig held at x0), disarm at once; the armed sample's values."""
    first = session.arm(timeout_s=2.0)
    session.disarm()
    return np.asarray(first.message.values)  # type: ignore[union-attr]


def _idle(session: RigSession, duration_s: float) -> None:
    """Poll (so heartbeats go on) for ``duration_s`` [s] while disarmed."""
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        session.poll()
        time.sleep(0.01)


@pytest.mark.slow
def test_a_rig_left_to_fall_after_a_disarm_refuses_the_next_arm_in_its_words(
    tmp_path: Path,
) -> None:
    x0 = (0.02, 0.0, 0.0, 0.0)  # 1.1°: upright, unstable, falls within ~1 s once let go
    config = EmulatorConfig("pendulum", x0=x0, sensors=False, seed=4, hold_after_disarm=False)
    with emulator(config) as emu, SerialLink(emu.port) as link:
        session = RigSession(link)
        session.handshake(timeout_s=5.0)
        assert _arm_then_disarm(session)[0] == pytest.approx(0.02, abs=1e-4)
        _idle(session, 2.5)  # fallen and hanging down
        with pytest.raises(DeviceFault) as info:
            session.arm(timeout_s=2.0)
    err = info.value
    assert err.code == "SOFT_LIMIT" and err.channel == 0 and abs(err.value) > ALPHA_LIMIT_RAD
    assert err.limit is not None and err.limit.state_name == "alpha"
    assert str(err).startswith(
        f"device fault SOFT_LIMIT: alpha = {err.value:.3g} rad outside ±0.262 rad "
        "(soft limit 0); the device refuses to arm while a state is outside its soft limit"
    ), str(err)


@pytest.mark.slow
def test_the_emulator_holds_the_rig_at_its_start_after_a_disarm(tmp_path: Path) -> None:
    device_log = tmp_path / "device.fllog"
    x0 = (0.02, 0.0, 0.0, 0.0)
    config = EmulatorConfig(
        "pendulum", x0=x0, sensors=False, seed=4, applied_log=str(device_log)
    )  # hold_after_disarm=True: the default
    with emulator(config) as emu, SerialLink(emu.port) as link:
        session = RigSession(link)
        session.handshake(timeout_s=5.0)
        for idle_s in (2.5, 0.5):  # two "runs": each starts where the first did
            y = _arm_then_disarm(session)
            # A sample within a period of arming: the rig, let go at rest, has barely moved.
            assert y[0] == pytest.approx(0.02, abs=1e-4) and y[1] == 0.0
            _idle(session, idle_s)  # 2.5 s: it would have fallen, were it not held
        last = session.arm(timeout_s=2.0)
        assert DeviceFlags.ARMED in last.message.flags  # type: ignore[union-attr]
        session.disarm()
    log = load_run_log(device_log)
    held = [e for e in log.events if e.kind == "held"]
    assert len(held) >= 2 and all(e.detail["x"] == list(x0) for e in held)
    # Every sample while disarmed after the first disarm shows the rig at x0, exactly.
    disarm = rows(log, AppliedEvent.DISARM)[0]
    samples = rows(log, AppliedEvent.SAMPLE)
    flags = log.channels["aux.flags"].astype(int)
    after = samples[(samples > disarm) & (flags[samples] & int(DeviceFlags.ARMED) == 0)]
    assert after.size > 1000  # 3 s at 500 Hz
    assert np.array_equal(log.x[after], np.tile(x0, (after.size, 1)))


@pytest.mark.slow
def test_a_soft_limit_stop_during_the_run_names_the_state_and_its_range() -> None:
    # Clipped to +10 V, the cart accelerates away and the pendulum tips past 15°.
    # A 100 ms watchdog: the shared machine's stalls must not stop the run before the limit.
    config = EmulatorConfig(
        "pendulum", x0=(0.0, 0.0, 0.0, 0.0), sensors=False, seed=5, watchdog_periods=50.0
    )
    with emulator(config) as emu:
        summary = run(_Constant(50.0), emu.port, RunOptions(duration_s=3.0, out_of_range="clip"))  # type: ignore[arg-type]
    assert summary.stop_reason is StopReason.DEVICE_FAULT
    detail = summary.stop_detail
    # The value is the state at the device's check: past the limit by how far the pendulum
    # moved in the tick that crossed it (more when the shared machine stalls the emulator).
    match = re.fullmatch(
        r"device reported SOFT_LIMIT: alpha = (-?[0-9.]+) rad outside ±0\.262 rad \(soft limit 0\)",
        detail,
    )
    assert match is not None, detail
    assert np.radians(15) <= abs(float(match.group(1))) < 1.0, detail
