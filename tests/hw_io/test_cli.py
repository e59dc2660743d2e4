"""``frictionlab emulate`` and ``frictionlab run`` (with a TOML controller config) as separate
processes over a pty; Ctrl-C."""

from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hw_io.emulator import AppliedEvent
from hw_io.runlog import load_run_log
from tests.hw_io.helpers import rows

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "frictionlab"]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_sigint_to_run_stops_safely_and_prints_the_summary(tmp_path: Path) -> None:
    device_log = tmp_path / "device.fllog"
    host_log = tmp_path / "host.fllog"
    emu = subprocess.Popen(
        [*CLI, "emulate", "pendulum", "--pty", "--rate-hz", "200", "--watchdog-periods", "50",
         "--x0", "0.01", "0", "0", "0", "--log", str(device_log), "--json"],
        cwd=REPO, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    host = None
    try:
        ready, _, _ = select.select([emu.stdout], [], [], 60.0)  # never block forever
        assert ready, "emulator printed nothing within 60 s"
        first = emu.stdout.readline()  # "emulating pendulum at 200 Hz on /dev/pts/N"
        assert first.startswith("emulating pendulum at 200 Hz on /dev/"), first
        port = first.split(" on ", 1)[1].strip()
        config = tmp_path / "lqg.toml"
        config.write_text(
            '[controller]\nname = "pendulum-lqg"\nrate_hz = 200\n[controller.params]\nR = [0.2]\n'
        )
        host = subprocess.Popen(
            [*CLI, "run", "pendulum", "--port", port, "--config", str(config),
             "--duration-s", "60", "--silence-timeout-s", "0.5",
             "--log", str(host_log), "--json"],
            cwd=REPO, stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            if host_log.exists() and load_run_log(host_log).data.shape[0] >= 100:
                break
            assert host.poll() is None, "run exited early"
            time.sleep(0.1)
        host.send_signal(signal.SIGINT)  # the operator's Ctrl-C
        out, _ = host.communicate(timeout=30)
        assert host.returncode == 1  # a stop other than completion
        summary = json.loads(out)
        for key in (
            "samples", "deadline_misses", "lateness_p50_us", "lateness_p99_us", "crc_errors",
            "resyncs", "seq_gaps", "faults", "stop_reason",
        ):  # fmt: skip
            assert key in summary
        assert summary["stop_reason"] == "interrupted" and summary["samples"] >= 100
        time.sleep(0.3)
        emu.send_signal(signal.SIGTERM)
        out, _ = emu.communicate(timeout=30)
        assert emu.returncode == 0
        report = json.loads(out)
        assert report["commands_applied"] == summary["commands_sent"] + 1
        assert report["faults"] == []
    finally:
        if host is not None:
            _stop(host)
        _stop(emu)
    device = load_run_log(device_log)
    assert device.complete
    applied = rows(device, AppliedEvent.COMMAND)
    assert device.u[applied[-1], 0] == 0.0  # the zero command, then the disarm
    assert device.t[rows(device, AppliedEvent.DISARM)[0]] >= device.t[applied[-1]]
    host_run = load_run_log(host_log)
    assert host_run.complete and host_run.summary["stop_reason"] == "interrupted"
    assert host_run.config["rate_hz"] == 200.0 and host_run.config["params"] == {"R": [0.2]}
    assert host_run.data.shape[0] == summary["samples"]
