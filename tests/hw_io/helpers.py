"""Shared helpers of the hw_io end-to-end tests: an emulator process that is always cleaned up."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from hw_io.emulator import AppliedEvent, EmulatorConfig, EmulatorProcess
from hw_io.runlog import RunLog


@contextlib.contextmanager
def emulator(config: EmulatorConfig) -> Iterator[EmulatorProcess]:
    """Start an emulator process; always stop it (and kill it if it hangs)."""
    emu = EmulatorProcess(config, start_timeout_s=60.0)
    try:
        emu.start()
        yield emu
    finally:
        emu.stop(timeout_s=10.0)


def rows(log: RunLog, event: AppliedEvent) -> np.ndarray:
    """Indices of the device-log rows of one event kind."""
    return np.flatnonzero(log.channels["aux.event"] == int(event))


def samples_by_seq(device_log: RunLog) -> dict[int, np.ndarray]:
    """The measurement the device sent, by the sample frame's sequence number."""
    idx = rows(device_log, AppliedEvent.SAMPLE)
    seq = device_log.channels["aux.seq"][idx].astype(int)
    return dict(zip(seq.tolist(), device_log.y[idx], strict=True))
