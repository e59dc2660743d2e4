"""Run logs: round trip, crash tolerance (truncation and kill -9 of the writer), trajectories."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hw_io.errors import RunLogError
from hw_io.runlog import Column, RunLogWriter, load_run_log, write_trajectory_log

COLUMNS = [Column("t", "t", "s"), Column("alpha", "y", "rad"), Column("u", "u", "V")]


def _rows(n: int) -> np.ndarray:
    i = np.arange(n, dtype=float)
    return np.column_stack([i * 0.002, np.sin(i), -i])


def test_round_trip_with_header_events_and_footer(tmp_path: Path) -> None:
    path = tmp_path / "run.fllog"
    rows = _rows(1000)
    config = {"controller": "pendulum-lqr", "rate_hz": 500.0, "q": [1.0, np.float64(2.0)]}
    with RunLogWriter(
        path, COLUMNS, config=config, handshake={"rig": "pendulum"}, chunk_rows=64
    ) as w:
        for k, row in enumerate(rows):
            w.append(row)
            if k == 500:
                w.event(row[0], "fault", code="WATCHDOG", value=float("nan"))
        w.close({"samples": 1000, "stop_reason": "COMPLETED"})
    log = load_run_log(path)
    assert log.complete and log.discarded_bytes == 0
    np.testing.assert_array_equal(log.data, rows)
    np.testing.assert_array_equal(log.channels["y.alpha"], rows[:, 1])
    np.testing.assert_array_equal(log.u[:, 0], rows[:, 2])
    assert log.x.shape == (1000, 0) and log.output_names == ("alpha",)
    assert log.config["q"] == [1.0, 2.0] and log.handshake["rig"] == "pendulum"
    assert [(e.t, e.kind, e.detail) for e in log.events] == [
        (rows[500, 0], "fault", {"code": "WATCHDOG", "value": None})
    ]
    assert log.summary == {"samples": 1000, "stop_reason": "COMPLETED"}


def test_truncated_file_keeps_every_complete_chunk(tmp_path: Path) -> None:
    path = tmp_path / "run.fllog"
    rows = _rows(320)
    writer = RunLogWriter(path, COLUMNS, chunk_rows=32)
    boundaries = [path.stat().st_size]  # after the header, then after each chunk
    for lo in range(0, 320, 32):
        writer.append_rows(rows[lo : lo + 32])
        boundaries.append(path.stat().st_size)
    writer.close()
    full = path.read_bytes()
    cuts = sorted({*range(0, len(full) + 1, 29), *(b + k for b in boundaries for k in (-1, 0, 1))})
    cut_path = tmp_path / "cut.fllog"
    for cut in (c for c in cuts if 0 <= c <= len(full)):
        cut_path.write_bytes(full[:cut])
        if cut < boundaries[0]:
            with pytest.raises(RunLogError):
                load_run_log(cut_path)
            continue
        log = load_run_log(cut_path)
        n_expected = 32 * (sum(b <= cut for b in boundaries) - 1)
        assert log.data.shape == (n_expected, 3), cut
        np.testing.assert_array_equal(log.data, rows[:n_expected])
        assert log.complete == (cut == len(full))
        assert log.discarded_bytes == cut - max(b for b in boundaries if b <= cut) or cut == len(
            full
        )


def test_not_a_run_log_is_refused_with_path(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"PK\x03\x04 something else")
    with pytest.raises(RunLogError, match=r"bad\.bin"):
        load_run_log(bad)
    with pytest.raises(ValueError, match="time column"):
        RunLogWriter(tmp_path / "x", [Column("alpha", "y")])


_WRITER_SCRIPT = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from hw_io.runlog import Column, RunLogWriter
    cols = [Column("t", "t", "s"), Column("i", "aux"), Column("s", "y")]
    w = RunLogWriter(sys.argv[1], cols, config={"who": "writer"}, chunk_rows=50,
                     flush_interval_s=10.0)
    i = 0
    while True:
        w.append([i * 1e-3, float(i), np.sin(i)])
        i += 1
        if w.rows_written and i % 50 == 0:
            print(w.rows_written, flush=True)
        time.sleep(2e-4)
    """
)


def test_log_survives_kill_9_of_the_writer(tmp_path: Path) -> None:
    path = tmp_path / "killed.fllog"
    proc = subprocess.Popen(
        [sys.executable, "-c", _WRITER_SCRIPT, str(path)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        reported = 0
        deadline = time.monotonic() + 30.0
        while reported < 1000 and time.monotonic() < deadline:
            if not select.select([proc.stdout], [], [], 5.0)[0]:
                continue  # no output yet; the deadline bounds the wait
            line = proc.stdout.readline()
            if not line:
                break
            reported = int(line)
        assert reported >= 1000, "writer did not get going"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    log = load_run_log(path)
    assert not log.complete and log.summary is None
    n = log.data.shape[0]
    assert n >= reported and n % 50 == 0
    i = np.arange(n, dtype=float)
    np.testing.assert_array_equal(log.channels["aux.i"], i)
    np.testing.assert_array_equal(log.channels["y.s"], np.sin(i))
    assert log.config == {"who": "writer"}


def test_trajectory_log_has_the_same_structure(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 101)
    x = np.column_stack([np.cos(t), -np.sin(t), t, np.ones_like(t)])
    traj = SimpleNamespace(
        t=t,
        x=x,
        u=np.sin(3 * t).reshape(-1, 1),
        y=x[:, [0, 2, 3]],
        d=np.zeros((101, 1)),
        state_names=("alpha", "alpha_dot", "x", "x_dot"),
        input_names=("u",),
        output_names=("alpha", "x", "x_dot"),
        disturbance_names=("F_d",),
        meta={"rig": "pendulum", "dt": 0.01},
        events=(),
    )
    log = load_run_log(write_trajectory_log(traj, tmp_path / "sim.fllog"))
    assert log.complete
    np.testing.assert_array_equal(log.t, t)
    np.testing.assert_array_equal(log.x, x)
    np.testing.assert_array_equal(log.channels["x.alpha_dot"], x[:, 1])
    np.testing.assert_array_equal(log.y, x[:, [0, 2, 3]])
    assert log.state_names == traj.state_names and log.disturbance_names == ("F_d",)
    assert log.meta == {"rig": "pendulum", "dt": 0.01}
    bad = SimpleNamespace(**{**traj.__dict__, "u": np.zeros((5, 1))})
    with pytest.raises(ValueError, match=r"trajectory\.u"):
        write_trajectory_log(bad, tmp_path / "bad.fllog")


def test_simulated_trajectory_and_rig_run_read_the_same_way(tmp_path: Path) -> None:
    plants = pytest.importorskip("plants", reason="plants package not installed")
    from frictionlab.controller_registry import build_controller

    controller = build_controller("pendulum-lqg", sample_time_s=0.01)
    traj = plants.simulate(
        plants.get_rig("pendulum"), controller, 1.0, x0=[0.02, 0.0, 0.0, 0.0], dt=5e-4, seed=1
    )
    log = load_run_log(write_trajectory_log(traj, tmp_path / "sim.fllog"))
    assert log.complete
    np.testing.assert_array_equal(log.t, traj.t)
    np.testing.assert_array_equal(log.x, traj.x)
    np.testing.assert_array_equal(log.u, traj.u)
    np.testing.assert_array_equal(log.y, traj.y)
    np.testing.assert_array_equal(
        log.channels["aux.u_requested"], np.asarray(traj.u_requested)[:, 0]
    )
    assert log.state_names == traj.state_names and log.output_names == traj.output_names
    assert len(log.events) == len(traj.events)
    for ev, orig in zip(log.events, traj.events, strict=True):
        assert ev.t == orig.t and ev.kind == orig.kind.name and ev.detail["joint"] == orig.joint


def test_caller_flushed_writer_writes_only_when_told_and_never_drops(tmp_path: Path) -> None:
    """``auto_flush=False`` (the runner's): rows wait in memory until :meth:`flush`.

    ``flush_due`` turns true at ``chunk_rows`` rows; a caller that never flushes still loses
    nothing: at two chunks' worth the buffer is written by ``append`` itself.
    """
    path = tmp_path / "run.fllog"
    rows = _rows(100)
    w = RunLogWriter(path, COLUMNS, chunk_rows=10, flush_interval_s=3600.0, auto_flush=False)
    for k in range(9):
        w.append(rows[k])
    assert not w.flush_due and w.rows_written == 0
    w.append(rows[9])
    assert w.flush_due and w.rows_written == 0  # due, but nothing written until asked
    w.flush()
    assert not w.flush_due and w.rows_written == 10
    for k in range(10, 31):  # never flushed: 20 rows buffered, the 21st forces a write
        w.append(rows[k])
    assert w.rows_written == 30
    for k in range(31, 100):
        w.append(rows[k])
    w.close()
    log = load_run_log(path)
    assert log.complete
    np.testing.assert_array_equal(log.data, rows)


def test_flush_is_due_when_the_oldest_row_is_older_than_the_interval(tmp_path: Path) -> None:
    w = RunLogWriter(
        tmp_path / "run.fllog", COLUMNS, chunk_rows=100, flush_interval_s=0.05, auto_flush=False
    )
    assert not w.flush_due  # nothing buffered: never due
    w.append(_rows(1)[0])
    assert not w.flush_due
    time.sleep(0.06)
    assert w.flush_due
    w.close()
