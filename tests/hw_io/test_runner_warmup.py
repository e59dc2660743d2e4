"""The controller's warm-up before arming: first-call costs stay out of the measured run.

The runner steps the controller ``warmup_steps`` times on one disarmed sample, discards the
commands, resets it, and only then arms; the run proper starts from a reset controller.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frictionlab.controller_registry import build_controller
from hw_io.emulator import AppliedEvent, EmulatorConfig
from hw_io.runlog import load_run_log
from hw_io.runner import RunOptions, StopReason, run
from tests.hw_io.helpers import emulator, rows


class _Recording:
    """The pendulum LQG, recording every reset and step (with its t and y)."""

    def __init__(self) -> None:
        self.inner = build_controller("pendulum-lqg", sample_time_s=0.002)
        self.sample_time = self.inner.sample_time
        self.name = "recording-lqg"
        self.calls: list[tuple[str, float, tuple[float, ...]]] = []

    def reset(self) -> None:
        self.calls.append(("reset", 0.0, ()))
        self.inner.reset()

    def warm_up(self) -> float:
        self.calls.append(("warm_up", 0.0, ()))
        return 0.0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        self.calls.append(("step", t, tuple(np.asarray(y, dtype=float))))
        return self.inner.step(t, y)


def _run(tmp_path: Path, warmup_steps: int) -> tuple:
    config = EmulatorConfig(
        "pendulum",
        rate_hz=500.0,
        watchdog_periods=125.0,
        x0=(0.01, 0.0, 0.0, 0.0),
        seed=3,
        applied_log=str(tmp_path / "device.fllog"),
    )
    controller = _Recording()
    with emulator(config) as emu:
        summary = run(
            controller,
            emu.port,
            RunOptions(
                duration_s=0.3,
                silence_timeout_s=0.5,
                warmup_steps=warmup_steps,
                log_path=str(tmp_path / "host.fllog"),
            ),
        )
    return summary, controller.calls, load_run_log(tmp_path / "device.fllog")


@pytest.mark.slow
@pytest.mark.parametrize("warmup_steps", [4, 0])
def test_warm_up_steps_then_resets_and_sends_nothing(tmp_path: Path, warmup_steps: int) -> None:
    summary, calls, device = _run(tmp_path, warmup_steps)
    assert summary.stop_reason is StopReason.COMPLETED, summary.stop_detail
    kinds = [c[0] for c in calls]
    resets = [i for i, k in enumerate(kinds) if k == "reset"]
    # reset (start) · warm_up() (also with 0 steps) · warm-up steps · reset · the run's steps,
    # one per processed sample.
    assert kinds.count("warm_up") == 1 and kinds[1] == "warm_up"
    expected_resets = [0, warmup_steps + 2] if warmup_steps else [0]
    assert resets == expected_resets
    warm = calls[2 : warmup_steps + 2]
    assert [c[1] for c in warm] == pytest.approx([k * 0.002 for k in range(warmup_steps)])
    assert len({c[2] for c in warm}) <= 1  # all on the same (disarmed) sample
    assert kinds[resets[-1] + 1 :].count("step") == summary.samples == summary.commands_sent
    # The device applied only the run's commands (and the final zero): warm-up sent none.
    assert rows(device, AppliedEvent.COMMAND).size == summary.commands_sent + 1
    assert rows(device, AppliedEvent.REFUSED).size == 0


def test_warmup_steps_must_be_a_non_negative_int() -> None:
    for bad in (-1, 2.5):
        with pytest.raises(ValueError, match="warmup_steps must be an int >= 0; got"):
            RunOptions(warmup_steps=bad)  # type: ignore[arg-type]
