"""``frictionlab emulate <rig> --port URL`` and ``frictionlab run`` as two real subprocesses.

The emulator serves the pendulum on ``socket://`` (as behind a serial-over-TCP server): a
null-modem relay in the test accepts both ends and copies bytes between them. The host's JSON
summary and the emulator's applied-command log must agree command for command. Every process
and socket is closed in ``finally`` blocks with timeouts, so nothing outlives a failing test.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hw_io.emulator import AppliedEvent
from hw_io.runlog import load_run_log
from tests.hw_io.helpers import rows

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "frictionlab"]


@contextlib.contextmanager
def _null_modem() -> Iterator[tuple[int, threading.Event]]:
    """A TCP port whose first two clients are wired to each other; yields (port, paired)."""
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(60.0)
    port = server.getsockname()[1]
    stop = threading.Event()
    paired = threading.Event()
    ends: list[socket.socket] = []

    def relay() -> None:
        # The relay is the serial cable: SCHED_FIFO for this thread when permitted, so a loaded
        # machine does not hold bytes back longer than the device's watchdog.
        with contextlib.suppress(AttributeError, OSError):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(55))
        try:
            while len(ends) < 2 and not stop.is_set():
                first, _ = server.accept()
                # No Nagle: a frame is forwarded when it arrives, as a serial line would.
                first.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                ends.append(first)
                # Bytes sent while the line has one end only are lost, as on a serial line.
                if len(ends) == 1:
                    first.setblocking(False)
            for end in ends:
                end.setblocking(True)
            paired.set()
            a, b = ends
            while not stop.is_set():
                readable, _, _ = select.select([a, b], [], [], 0.05)
                for src in readable:
                    data = src.recv(65536)
                    if not data:
                        return
                    (b if src is a else a).sendall(data)
        except OSError:
            return

    def drain_lonely_end() -> None:
        while not paired.is_set() and not stop.is_set():
            if ends:
                with contextlib.suppress(BlockingIOError, OSError):
                    ends[0].recv(65536)
            time.sleep(0.01)

    threads = [threading.Thread(target=f, daemon=True) for f in (relay, drain_lonely_end)]
    for t in threads:
        t.start()
    try:
        yield port, paired
    finally:
        stop.set()
        for s in (*ends, server):
            s.close()
        for t in threads:
            t.join(5.0)


def _kill(proc: subprocess.Popen | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_emulate_on_a_url_serves_run_in_another_process(tmp_path: Path) -> None:
    device_log = tmp_path / "device.fllog"
    host_log = tmp_path / "host.fllog"
    emu = host = None
    with _null_modem() as (port, paired):
        url = f"socket://127.0.0.1:{port}"
        try:
            emu = subprocess.Popen(
                [*CLI, "emulate", "pendulum", "--port", url, "--rate-hz", "200",
                 "--watchdog-periods", "50", "--x0", "0.01", "0", "0", "0", "--seed", "4",
                 "--log", str(device_log), "--json"],
                cwd=REPO, stdout=subprocess.PIPE, text=True,
            )  # fmt: skip
            ready, _, _ = select.select([emu.stdout], [], [], 60.0)  # never block forever
            assert ready, "emulator printed nothing within 60 s"
            first = emu.stdout.readline()
            assert first.strip() == f"emulating pendulum at 200 Hz on {url}", first
            host = subprocess.Popen(
                [*CLI, "run", "pendulum", "--port", url, "--controller", "pendulum-lqg",
                 "--rate-hz", "200", "--duration-s", "2", "--silence-timeout-s", "1.0",
                 "--log", str(host_log), "--json"],
                cwd=REPO, stdout=subprocess.PIPE, text=True,
            )  # fmt: skip
            out, _ = host.communicate(timeout=90)
            assert paired.is_set()
            assert host.returncode == 0, out
            summary = json.loads(out)
            emu.send_signal(signal.SIGTERM)
            emu_out, _ = emu.communicate(timeout=30)
            assert emu.returncode == 0
            report = json.loads(emu_out)
        finally:
            _kill(host)
            _kill(emu)
    assert summary["stop_reason"] == "completed", summary["stop_detail"]
    assert summary["faults"] == [] and summary["crc_errors"] == 0 == summary["seq_gaps"]
    assert summary["samples"] >= 0.75 * 2.0 * 200 and summary["commands_sent"] == summary["samples"]
    # Heartbeats flowed both ways for the whole run (10 Hz).
    assert summary["heartbeats_sent"] >= 15 and summary["heartbeats_answered"] >= 10
    assert report["commands_applied"] == summary["commands_sent"] + 1  # + the final zero
    assert report["faults"] == [] and report["commands_refused"] == 0
    # What the "hardware" applied is what the host sent, command for command, in order
    # (float32 on the wire), then the zero command and the disarm.
    host_run = load_run_log(host_log)
    device = load_run_log(device_log)
    assert device.complete and host_run.complete
    applied = rows(device, AppliedEvent.COMMAND)
    sent = host_run.channels["u.u"].astype(np.float32)
    np.testing.assert_array_equal(device.u[applied[:-1], 0].astype(np.float32), sent)
    assert device.u[applied[-1], 0] == 0.0
    assert device.t[rows(device, AppliedEvent.DISARM)[0]] >= device.t[applied[-1]]
    assert len(rows(device, AppliedEvent.HOST_HEARTBEAT)) >= summary["heartbeats_answered"]
