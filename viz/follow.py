"""Follow a run log while it is written and show it in a :class:`~viz.live.LiveView`.

This is how a rig run is watched live without touching its real-time loop: the runner writes
its run log as it goes (:mod:`hw_io.runlog`: one CHUNK record per few hundred rows, flushed),
and another process — ``frictionlab view LOG --follow`` — reads only the bytes appended since
its last look and pushes the newest row to the live view. The loop and the browser never share
a process, a lock or a queue.

The reader follows the record format documented in :mod:`hw_io.runlog` (preamble
``MAGIC u16 version``, then ``u32 length | u8 kind | body | u32 crc32(kind ‖ body)``); a record
not yet completely on disk is read on the next poll.
"""

from __future__ import annotations

import enum
import json
import logging
import struct
import threading
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from viz._validation import check_positive
from viz.errors import RunLogError, UnknownRig
from viz.geometry import rig_names
from viz.replay import STATE_NAMES, infer_rig, states_from_outputs

logger = logging.getLogger(__name__)

_PREAMBLE = struct.Struct("<8sH")
_HEAD = struct.Struct("<IB")
_CRC = struct.Struct("<I")
_ROWS = struct.Struct("<I")


class RunLogTail:
    """Incremental reader of a run log that may still be growing.

    Parameters
    ----------
    path : str or Path
        The run log.

    Attributes
    ----------
    columns : list of (name, group)
        From the header, once read (empty before).
    meta, handshake : dict
        From the header.
    finished : bool
        The footer has been read (the writer closed the log).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._offset = 0
        self.columns: list[tuple[str, str]] = []
        self.meta: dict[str, Any] = {}
        self.handshake: dict[str, Any] = {}
        self.finished = False

    def poll(self) -> np.ndarray:
        """Rows appended since the last call, shape ``(k, n_columns)`` (``k`` may be 0).

        Raises
        ------
        RunLogError
            If the file is not a run log of a known format version.
        """
        from hw_io.runlog import FORMAT_VERSION, MAGIC, RecordKind

        try:
            with self.path.open("rb") as f:
                f.seek(self._offset)
                raw = f.read()
        except FileNotFoundError:
            return np.empty((0, len(self.columns)))
        pos = 0
        if self._offset == 0:
            if len(raw) < _PREAMBLE.size:
                return np.empty((0, 0))
            magic, version = _PREAMBLE.unpack_from(raw)
            if magic != MAGIC or version != FORMAT_VERSION:
                raise RunLogError(str(self.path), f"not a version-{FORMAT_VERSION} run log")
            pos = _PREAMBLE.size
        blocks: list[np.ndarray] = []
        while pos + _HEAD.size <= len(raw):
            length, kind = _HEAD.unpack_from(raw, pos)
            end = pos + _HEAD.size + length + _CRC.size
            if end > len(raw):
                break  # still being written
            body = raw[pos + _HEAD.size : end - _CRC.size]
            if _CRC.unpack_from(raw, end - _CRC.size)[0] != zlib.crc32(bytes([kind]) + body):
                break  # a torn write: the next poll sees the whole record
            pos = end
            if kind == RecordKind.HEADER:
                header = json.loads(body)
                self.columns = [(c["name"], c["group"]) for c in header["columns"]]
                self.meta = dict(header.get("meta") or {})
                self.handshake = dict(header.get("handshake") or {})
            elif kind == RecordKind.CHUNK and self.columns:
                (n_rows,) = _ROWS.unpack_from(body)
                values = np.frombuffer(body, dtype="<f8", offset=_ROWS.size)
                blocks.append(values.reshape(n_rows, len(self.columns)))
            elif kind == RecordKind.FOOTER:
                self.finished = True
        self._offset += pos
        if not blocks:
            return np.empty((0, len(self.columns)))
        return np.concatenate(blocks)

    def rig(self, given: str | None = None) -> str:
        """The rig of the log: ``given``, else the header's meta/handshake, else the names."""
        for candidate in (given, self.meta.get("rig"), self.handshake.get("rig")):
            if isinstance(candidate, str) and candidate in STATE_NAMES:
                return candidate
        names = self.names("x") or self.names("y")
        found = infer_rig(names)
        if found is None:
            raise UnknownRig(f"log with columns {names}", rig_names())
        return found

    def names(self, group: str) -> tuple[str, ...]:
        """Column names of ``group`` (``"x"``, ``"y"``, ...)."""
        return tuple(n for n, g in self.columns if g == group)

    def states(self, rows: np.ndarray, rig: str) -> np.ndarray:
        """Drawable states of ``rows``: the ``x`` columns, or the ``y`` columns placed."""
        groups = [g for _, g in self.columns]
        x_idx = [i for i, g in enumerate(groups) if g == "x"]
        if x_idx:
            return rows[:, x_idx]
        y_idx = [i for i, g in enumerate(groups) if g == "y"]
        return states_from_outputs(rig, rows[:, y_idx], self.names("y"))


class FollowStatus(enum.Enum):
    """Why :func:`follow_run_log` returned."""

    #: The writer closed the log (footer read).
    FINISHED = "finished"
    #: No new rows for ``idle_timeout_s``.
    IDLE = "idle"
    #: The ``stop`` event was set.
    STOPPED = "stopped"


@dataclass(frozen=True)
class FollowResult:
    """Outcome of :func:`follow_run_log`.

    Attributes
    ----------
    status : FollowStatus
    rig : str
    rows_read : int
        Rows read from the log.
    frames_pushed : int
        Rows handed to the view (the newest of each poll).
    last_t_s : float
        Time column of the last row [s] (NaN if none).
    """

    status: FollowStatus
    rig: str
    rows_read: int
    frames_pushed: int
    last_t_s: float


def follow_run_log(
    path: str | Path,
    view: Any,
    *,
    rig: str | None = None,
    poll_s: float = 0.05,
    idle_timeout_s: float = 30.0,
    stop: threading.Event | None = None,
) -> FollowResult:
    """Push the newest row of a growing run log to ``view`` every ``poll_s`` seconds.

    Parameters
    ----------
    path : str or Path
        The run log being written.
    view : viz.live.LiveView
        Anything with ``push(t, x)``; started by the caller.
    rig : str, optional
        Override the rig named in the log.
    poll_s : float
        Polling period [s].
    idle_timeout_s : float
        Give up after this long without new rows [s].
    stop : threading.Event, optional
        Set it to end the follow early.

    Returns
    -------
    FollowResult
    """
    period = check_positive("poll_s", poll_s)
    idle = check_positive("idle_timeout_s", idle_timeout_s)
    tail = RunLogTail(path)
    name: str | None = None
    rows_read = pushed = 0
    last_t = float("nan")
    last_new = time.monotonic()
    status = FollowStatus.IDLE
    while True:
        rows = tail.poll()
        if rows.shape[0]:
            name = name or tail.rig(rig)
            rows_read += rows.shape[0]
            t_index = next(i for i, (_, g) in enumerate(tail.columns) if g == "t")
            newest = rows[-1:]
            last_t = float(newest[0, t_index])
            view.push(last_t, tail.states(newest, name)[0])
            pushed += 1
            last_new = time.monotonic()
        if tail.finished:
            status = FollowStatus.FINISHED
            break
        if stop is not None and stop.is_set():
            status = FollowStatus.STOPPED
            break
        if time.monotonic() - last_new > idle:
            status = FollowStatus.IDLE
            break
        if stop is not None:
            stop.wait(period)
        else:
            time.sleep(period)
    if name is None:
        name = tail.rig(rig) if tail.columns else (rig or "")
    logger.info("followed %s: %s after %d rows", path, status.value, rows_read)
    return FollowResult(status, name, rows_read, pushed, last_t)


def log_rig(path: str | Path, *, rig: str | None = None, timeout_s: float = 10.0) -> str:
    """The rig of a (possibly still empty) run log, waiting up to ``timeout_s`` for its header.

    Raises
    ------
    RunLogError
        If no header appears in time.
    """
    tail = RunLogTail(path)
    deadline = time.monotonic() + check_positive("timeout_s", timeout_s)
    while not tail.columns:
        tail.poll()
        if tail.columns:
            break
        if time.monotonic() > deadline:
            raise RunLogError(str(path), f"no run-log header within {timeout_s:g} s")
        time.sleep(0.05)
    return tail.rig(rig)
