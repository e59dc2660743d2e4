"""RunOptions refuses timing it cannot honour, naming the option; a run that processed no
sample is never reported completed."""

from __future__ import annotations

import math

import pytest

from frictionlab.controller_registry import build_controller
from hw_io.emulator import EmulatorConfig
from hw_io.runner import RunOptions, StopReason, run
from tests.hw_io.helpers import emulator

NAN, INF = math.nan, math.inf


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"phase_s": -1.0}, "phase_s must be a finite number of seconds >= 0; got -1.0"),
        ({"phase_s": NAN}, "phase_s must be a finite number of seconds >= 0; got nan"),
        ({"phase_s": 0.002, "rate_hz": 500.0}, "phase_s must be in [0, period) = [0, 0.002) s"),
        ({"handshake_timeout_s": NAN}, "handshake_timeout_s must be a finite number of seconds > 0; got nan"),
        ({"handshake_timeout_s": -1.0}, "handshake_timeout_s must be a finite number of seconds > 0; got -1.0"),
        ({"arm_timeout_s": -1.0}, "arm_timeout_s must be a finite number of seconds > 0; got -1.0"),
        ({"arm_timeout_s": INF}, "arm_timeout_s must be a finite number of seconds > 0; got inf"),
        ({"silence_timeout_s": INF}, "silence_timeout_s must be a finite number of seconds > 0; got inf"),
        ({"silence_timeout_s": NAN}, "silence_timeout_s must be a finite number of seconds > 0; got nan"),
        ({"duration_s": -1.0}, "duration_s must be a finite number of seconds > 0; got -1.0"),
        ({"rate_hz": NAN}, "rate_hz must be in (0, 20000] Hz; got nan"),
        ({"warmup_steps": True}, "warmup_steps must be an int >= 0; got True"),
        ({"expected_rig": ""}, "expected_rig must be None or a rig name of 1 to 255 UTF-8 bytes"),
        ({"expected_rig": "x" * 256}, "expected_rig must be None or a rig name of 1 to 255 UTF-8"),
        ({"expected_rig": 3}, "(as a device's Hello announces it); got 3"),
    ],
)  # fmt: skip
def test_bad_timing_is_refused_naming_the_option_and_the_value(
    kwargs: dict[str, float], message: str
) -> None:
    with pytest.raises(ValueError) as info:
        RunOptions(**kwargs)
    assert message in str(info.value)


def test_good_timing_is_accepted() -> None:
    opts = RunOptions(duration_s=1e9, phase_s=0.0, rate_hz=500.0, arm_timeout_s=0.5)
    assert opts.duration_s == 1e9 and opts.phase_s == 0.0
    assert RunOptions(expected_rig="custom-rig").expected_rig == "custom-rig"  # any str8 name


def test_phase_past_the_controllers_period_is_refused_before_the_handshake() -> None:
    # rate_hz unknown to RunOptions (taken from the controller): checked by run(), before any
    # byte is exchanged, so an unusable link shows it was never touched.
    controller = build_controller("pendulum-lqr", sample_time_s=0.002, rig="pendulum")
    with pytest.raises(
        ValueError, match=r"phase_s must be in \[0, period\) = \[0, 0\.002\) s; got 0\.005"
    ):
        run(controller, object(), RunOptions(phase_s=0.005))  # type: ignore[arg-type]


@pytest.mark.slow
def test_a_run_that_processed_no_sample_is_not_reported_completed() -> None:
    # 1 ns: the loop reaches the end at its first deadline, before any sample is used.
    rate_hz = 500.0
    config = EmulatorConfig("pendulum", rate_hz=rate_hz, x0=(0.0, 0.0, 0.0, 0.0), seed=3)
    controller = build_controller("pendulum-lqr", sample_time_s=1.0 / rate_hz, rig="pendulum")
    with emulator(config) as emu:
        summary = run(controller, emu.port, RunOptions(duration_s=1e-9, warmup_steps=0))
    assert summary.samples == 0 and summary.commands_sent == 0
    assert summary.stop_reason is StopReason.RIG_SILENT
    assert "without one sensor sample processed" in summary.stop_detail
