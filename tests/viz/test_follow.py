"""Following a run log while it is written: only appended bytes are read, the newest row wins."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from viz.follow import FollowStatus, RunLogTail, follow_run_log

runlog = pytest.importorskip("hw_io.runlog", reason="hw_io.runlog not available")

COLUMNS = [
    runlog.Column("t", "t", "s"),
    runlog.Column("alpha", "y", "rad"),
    runlog.Column("x", "y", "m"),
    runlog.Column("x_dot", "y", "m/s"),
    runlog.Column("u", "u", "V"),
]


class _Recorder:
    def __init__(self) -> None:
        self.frames: list[tuple[float, np.ndarray]] = []

    def push(self, t: float, x: Any) -> None:
        self.frames.append((t, np.asarray(x)))


def _row(k: int) -> list[float]:
    t = 0.01 * k
    return [t, 0.1 * np.sin(t), 0.2 * t, 0.2, 1.0]


def test_tail_reads_only_complete_new_records(tmp_path: Path) -> None:
    path = tmp_path / "run.fllog"
    writer = runlog.RunLogWriter(path, COLUMNS, meta={"rig": "pendulum"}, chunk_rows=10)
    tail = RunLogTail(path)
    for k in range(25):
        writer.append(_row(k))
    first = tail.poll()
    assert first.shape == (20, 5)  # two full chunks on disk, five rows still buffered
    np.testing.assert_allclose(first[-1], _row(19))
    # Cut the file mid-record: the tail waits for the rest instead of failing.
    writer.flush()
    size = path.stat().st_size
    assert tail.poll().shape == (5, 5)
    writer.close()
    assert tail.poll().shape == (0, 5) and tail.finished
    truncated = tmp_path / "torn.fllog"
    truncated.write_bytes(path.read_bytes()[: size - 7])
    torn = RunLogTail(truncated)
    assert torn.poll().shape == (20, 5) and not torn.finished
    assert tail.rig() == "pendulum"
    states = tail.states(first[-1:], "pendulum")
    np.testing.assert_allclose(states[0], [_row(19)[1], 0.0, _row(19)[2], 0.2])


def test_follow_pushes_the_newest_row_until_the_log_closes(tmp_path: Path) -> None:
    path = tmp_path / "live.fllog"
    writer = runlog.RunLogWriter(path, COLUMNS, meta={"rig": "pendulum"}, chunk_rows=5)
    done = threading.Event()

    def produce() -> None:
        for k in range(60):
            writer.append(_row(k))
            if k % 5 == 4:
                done.wait(0.01)
        writer.close()

    producer = threading.Thread(target=produce)
    view = _Recorder()
    producer.start()
    result = follow_run_log(path, view, poll_s=0.005, idle_timeout_s=10.0)
    producer.join(10)
    assert result.status is FollowStatus.FINISHED and result.rig == "pendulum"
    assert result.rows_read == 60 and result.last_t_s == pytest.approx(0.59)
    assert 1 <= result.frames_pushed <= 12
    t_last, x_last = view.frames[-1]
    assert t_last == pytest.approx(0.59)
    np.testing.assert_allclose(x_last[[0, 2, 3]], _row(59)[1:4])


def test_follow_gives_up_when_the_log_goes_quiet(tmp_path: Path) -> None:
    path = tmp_path / "quiet.fllog"
    writer = runlog.RunLogWriter(path, COLUMNS, meta={"rig": "pendulum"}, chunk_rows=1)
    writer.append(_row(0))
    result = follow_run_log(path, _Recorder(), poll_s=0.01, idle_timeout_s=0.2)
    writer.close()
    assert result.status is FollowStatus.IDLE and result.rows_read == 1
