"""Run logs: time series written as the run goes, readable after a crash.

One format serves rig runs (:mod:`hw_io.runner`), the emulator's device-side log and simulated
runs (:func:`write_trajectory_log`), so viz and analysis read them all with :func:`load_run_log`.

File format (all integers little-endian)::

    file   := MAGIC record*
    MAGIC  := b"FLRUNLOG" u16 format_version (= 1)
    record := u32 length | u8 kind | body[length] | u32 crc32(kind ‖ body)

==========  =====  ==========================================================================
kind        value  body
==========  =====  ==========================================================================
HEADER      1      UTF-8 JSON: ``{"columns": [{"name", "group", "unit"}, ...], "config",
                   "handshake", "meta"}``; exactly one, first
CHUNK       2      u32 n_rows, then ``n_rows × n_columns`` float64, row-major
EVENT       3      UTF-8 JSON ``{"t": seconds, "kind": str, "detail": {...}}``
FOOTER      4      UTF-8 JSON summary; present only if the writer closed normally
==========  =====  ==========================================================================

The writer buffers rows and appends one CHUNK every ``chunk_rows`` rows or ``flush_interval_s``
seconds, flushing the file each time, so a crash (or ``kill -9``) of the writer loses at most the
rows since the last chunk (with ``auto_flush=False``, as the runner writes chunks only in the
slack between ticks, up to two chunks: ``2 * chunk_rows`` rows); the loader stops at the first truncated or CRC-failing record and
reports that the log is incomplete.

Columns belong to a group — ``"t"`` (the time column, named ``t``), ``"x"`` (state), ``"u"``
(input), ``"y"`` (output), ``"d"`` (disturbance) or ``"aux"`` (anything else) — and the channel
name is ``"<group>.<name>"`` (``"y.alpha"``) except for ``"t"``.
"""

from __future__ import annotations

import enum
import json
import logging
import math
import os
import struct
import time
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hw_io.errors import RunLogError

_log = logging.getLogger(__name__)

MAGIC = b"FLRUNLOG"
FORMAT_VERSION = 1
_PREAMBLE = struct.Struct("<8sH")
_RECORD_HEAD = struct.Struct("<IB")
_RECORD_CRC = struct.Struct("<I")
_ROWS = struct.Struct("<I")

#: Groups a column may belong to.
GROUPS = ("t", "x", "u", "y", "d", "aux")


class RecordKind(enum.IntEnum):
    """Kind byte of a run-log record."""

    HEADER = 1
    CHUNK = 2
    EVENT = 3
    FOOTER = 4


@dataclass(frozen=True)
class Column:
    """One column of a run log.

    Attributes
    ----------
    name : str
        Signal name (``"alpha"``), or ``"t"`` for the time column.
    group : str
        One of :data:`GROUPS`.
    unit : str
        SI unit.
    """

    name: str
    group: str
    unit: str = ""

    def __post_init__(self) -> None:
        if self.group not in GROUPS:
            raise ValueError(f"column group must be one of {GROUPS}; got {self.group!r}")
        if not self.name or "." in self.name:
            raise ValueError(f"column name must be non-empty without '.'; got {self.name!r}")

    @property
    def channel(self) -> str:
        """Channel key: ``"t"`` or ``"<group>.<name>"``."""
        return "t" if self.group == "t" else f"{self.group}.{self.name}"


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, enum.Enum):
        return value.name
    if hasattr(value, "__dataclass_fields__"):
        return {k: getattr(value, k) for k in value.__dataclass_fields__}
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, frozenset | set | tuple):
        return list(value)
    return repr(value)


def _clean(value: Any) -> Any:
    """Make floats JSON-legal (non-finite → None) recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def _json_bytes(value: Any) -> bytes:
    # Round-trip through json once so dataclasses/arrays become plain values before cleaning.
    plain = json.loads(json.dumps(value, default=_json_default))
    return json.dumps(_clean(plain), allow_nan=False, separators=(",", ":")).encode("utf-8")


def _record(kind: RecordKind, body: bytes) -> bytes:
    head = _RECORD_HEAD.pack(len(body), int(kind))
    return head + body + _RECORD_CRC.pack(zlib.crc32(head[4:] + body))


class RunLogWriter:
    """Append rows to a run log as a run goes.

    Parameters
    ----------
    path : str or Path
        File to create (overwritten).
    columns : sequence of Column
        The columns; exactly one must be the time column (group ``"t"``), and it comes first.
    config : mapping, optional
        The full run configuration (controller, rates, options), stored in the header.
    handshake : mapping, optional
        The protocol handshake (the device's :class:`hw_io.messages.Hello`), stored in the header.
    meta : mapping, optional
        Anything else (rig name, state names, git revision, ...).
    chunk_rows : int
        Rows per chunk; a chunk is written when this many rows are buffered.
    flush_interval_s : float
        A chunk is also written when the oldest buffered row is older than this [s].
    fsync : bool
        Also ``os.fsync`` after every chunk (survives power loss, costs milliseconds).
    auto_flush : bool
        Write a chunk from :meth:`append` as soon as one is due (default). ``False``: the
        caller writes it with :meth:`flush` when :attr:`flush_due` says so, at a moment of its
        choosing (the runner: after a tick, when the time to the next deadline allows); the
        buffer then holds two chunks, and :meth:`append` flushes only when it is full.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "run.fllog"
    >>> with RunLogWriter(path, [Column("t", "t", "s"), Column("alpha", "y", "rad")]) as w:
    ...     w.append([0.0, 0.1])
    ...     w.append([0.002, 0.09])
    >>> load_run_log(path).channels["y.alpha"].tolist()
    [0.1, 0.09]
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        columns: Sequence[Column],
        *,
        config: Mapping[str, Any] | None = None,
        handshake: Mapping[str, Any] | None = None,
        meta: Mapping[str, Any] | None = None,
        chunk_rows: int = 256,
        flush_interval_s: float = 0.25,
        fsync: bool = False,
        auto_flush: bool = True,
    ) -> None:
        cols = tuple(columns)
        if not cols or cols[0].group != "t" or sum(c.group == "t" for c in cols) != 1:
            raise ValueError(
                "columns must start with the one time column Column('t', 't', 's'); got "
                f"{[c.channel for c in cols]}"
            )
        channels = [c.channel for c in cols]
        if len(set(channels)) != len(channels):
            raise ValueError(f"columns must have distinct channels; got {channels}")
        if chunk_rows < 1:
            raise ValueError(f"chunk_rows must be >= 1; got {chunk_rows}")
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s must be > 0; got {flush_interval_s}")
        self.path = Path(path)
        self.columns = cols
        self._chunk_rows = int(chunk_rows)
        self._auto_flush = bool(auto_flush)
        capacity = chunk_rows if auto_flush else 2 * chunk_rows
        self._buffer = np.empty((capacity, len(cols)), dtype="<f8")
        self._n = 0
        self._rows_written = 0
        self._oldest_s = 0.0
        self._flush_interval_s = float(flush_interval_s)
        self._fsync = fsync
        self._file = open(self.path, "wb")
        header = {
            "columns": [{"name": c.name, "group": c.group, "unit": c.unit} for c in cols],
            "config": dict(config or {}),
            "handshake": dict(handshake or {}),
            "meta": dict(meta or {}),
        }
        self._file.write(_PREAMBLE.pack(MAGIC, FORMAT_VERSION))
        self._file.write(_record(RecordKind.HEADER, _json_bytes(header)))
        self._sync()

    @property
    def rows_written(self) -> int:
        """Rows already in the file (not counting buffered ones)."""
        return self._rows_written

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._file.closed

    def append(self, row: Sequence[float] | NDArray[np.float64]) -> None:
        """Buffer one row (``len(columns)`` floats); writes a chunk when one is due."""
        if np.shape(row) != (self._buffer.shape[1],):
            raise ValueError(
                f"row must have {self._buffer.shape[1]} values (one per column: "
                f"{', '.join(c.channel for c in self.columns)}); got shape {np.shape(row)}"
            )
        if self._n == self._buffer.shape[0]:
            self.flush()  # full (a caller that flushes itself left it too long)
        if self._n == 0:
            self._oldest_s = time.monotonic()
        self._buffer[self._n] = row
        self._n += 1
        if self._auto_flush and self.flush_due:
            self.flush()

    @property
    def flush_due(self) -> bool:
        """Whether a chunk is due: ``chunk_rows`` rows buffered, or the oldest is too old."""
        return self._n >= self._chunk_rows or (
            self._n > 0 and time.monotonic() - self._oldest_s > self._flush_interval_s
        )

    def append_rows(self, rows: NDArray[np.float64]) -> None:
        """Write a block of rows, shape ``(n, len(columns))``, as chunks."""
        rows = np.asarray(rows, dtype="<f8")
        if rows.ndim != 2 or rows.shape[1] != len(self.columns):
            raise ValueError(
                f"rows must have shape (n, {len(self.columns)}); got shape {rows.shape}"
            )
        self.flush()
        step = self._chunk_rows
        for lo in range(0, rows.shape[0], step):
            self._write_chunk(rows[lo : lo + step])
        self._sync()

    def event(
        self, t: float, kind: str, fields: Mapping[str, Any] | None = None, /, **detail: Any
    ) -> None:
        """Write an event record (and the rows buffered before it, to keep the order).

        The event's detail is ``fields`` updated with the keyword arguments (any key, ``detail``
        included).
        """
        self.flush()
        body = _json_bytes({"t": float(t), "kind": kind, "detail": {**(fields or {}), **detail}})
        self._file.write(_record(RecordKind.EVENT, body))
        self._sync()

    def flush(self) -> None:
        """Write the buffered rows as one chunk and flush the file."""
        if self._n:
            self._write_chunk(self._buffer[: self._n])
            self._n = 0
            self._sync()

    def close(self, summary: Mapping[str, Any] | None = None) -> None:
        """Flush, write the footer (``summary``) and close; idempotent."""
        if self._file.closed:
            return
        self.flush()
        self._file.write(_record(RecordKind.FOOTER, _json_bytes(dict(summary or {}))))
        self._sync()
        self._file.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _write_chunk(self, rows: NDArray[np.float64]) -> None:
        body = _ROWS.pack(rows.shape[0]) + np.ascontiguousarray(rows, dtype="<f8").tobytes()
        self._file.write(_record(RecordKind.CHUNK, body))
        self._rows_written += rows.shape[0]

    def _sync(self) -> None:
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())


@dataclass(frozen=True)
class RunLogEvent:
    """An event of a run (fault, stop, arm, ...).

    Attributes
    ----------
    t : float
        Time [s] on the log's time axis.
    kind : str
        Event kind (``"stop"``, ``"fault"``, ``"watchdog"``, ...).
    detail : mapping
        Event data.
    """

    t: float
    kind: str
    detail: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RunLog:
    """A loaded run log (rig run, emulator log or simulated trajectory).

    Attributes
    ----------
    path : Path
        The file.
    columns : tuple of Column
        The columns, in file order.
    data : ndarray, shape (n_rows, n_columns)
        All rows.
    config, handshake, meta : mapping
        From the header.
    events : tuple of RunLogEvent
        In file order.
    summary : mapping or None
        The footer; ``None`` if the writer did not close normally.
    complete : bool
        ``True`` if the file ended exactly after a valid footer.
    discarded_bytes : int
        Bytes after the last valid record (a partial record from a crash).
    """

    path: Path
    columns: tuple[Column, ...]
    data: NDArray[np.float64]
    config: Mapping[str, Any]
    handshake: Mapping[str, Any]
    meta: Mapping[str, Any]
    events: tuple[RunLogEvent, ...]
    summary: Mapping[str, Any] | None
    complete: bool
    discarded_bytes: int

    @property
    def channels(self) -> Mapping[str, NDArray[np.float64]]:
        """Column arrays keyed by channel (``"t"``, ``"y.alpha"``, ...), read-only views."""
        out = {}
        for i, col in enumerate(self.columns):
            view = self.data[:, i]
            view.flags.writeable = False
            out[col.channel] = view
        return MappingProxyType(out)

    def names(self, group: str) -> tuple[str, ...]:
        """Names of the columns of ``group`` (``"x"``, ``"u"``, ``"y"``, ``"d"``, ``"aux"``)."""
        if group not in GROUPS:
            raise ValueError(f"group must be one of {GROUPS}; got {group!r}")
        return tuple(c.name for c in self.columns if c.group == group)

    def group(self, group: str) -> NDArray[np.float64]:
        """The columns of ``group`` as an array of shape ``(n_rows, n_in_group)``."""
        idx = [i for i, c in enumerate(self.columns) if c.group == group]
        if group not in GROUPS:
            raise ValueError(f"group must be one of {GROUPS}; got {group!r}")
        return self.data[:, idx]

    @property
    def t(self) -> NDArray[np.float64]:
        """Time column [s], shape ``(n_rows,)``."""
        return self.data[:, 0]

    @property
    def x(self) -> NDArray[np.float64]:
        """States, shape ``(n_rows, n_states)`` (zero columns if not logged)."""
        return self.group("x")

    @property
    def u(self) -> NDArray[np.float64]:
        """Inputs, shape ``(n_rows, n_inputs)``."""
        return self.group("u")

    @property
    def y(self) -> NDArray[np.float64]:
        """Outputs, shape ``(n_rows, n_outputs)``."""
        return self.group("y")

    @property
    def d(self) -> NDArray[np.float64]:
        """Disturbances, shape ``(n_rows, n_disturbances)`` (zero columns if not logged)."""
        return self.group("d")

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the ``x`` columns."""
        return self.names("x")

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the ``u`` columns."""
        return self.names("u")

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the ``y`` columns."""
        return self.names("y")

    @property
    def disturbance_names(self) -> tuple[str, ...]:
        """Names of the ``d`` columns."""
        return self.names("d")


def _read_records(raw: bytes, path: Path) -> tuple[list[tuple[RecordKind, bytes]], int]:
    """Split ``raw`` (after the preamble) into records; return them and the discarded tail."""
    records = []
    pos = 0
    while pos < len(raw):
        if pos + _RECORD_HEAD.size > len(raw):
            break
        length, kind = _RECORD_HEAD.unpack_from(raw, pos)
        end = pos + _RECORD_HEAD.size + length + _RECORD_CRC.size
        if end > len(raw):
            break
        body = raw[pos + _RECORD_HEAD.size : end - _RECORD_CRC.size]
        (crc,) = _RECORD_CRC.unpack_from(raw, end - _RECORD_CRC.size)
        if crc != zlib.crc32(bytes([kind]) + body):
            _log.warning("%s: record at byte %d fails its CRC; reading stops there", path, pos)
            break
        try:
            records.append((RecordKind(kind), body))
        except ValueError:
            _log.warning("%s: unknown record kind %d at byte %d; skipped", path, kind, pos)
        pos = end
    return records, len(raw) - pos


def load_run_log(path: str | os.PathLike[str]) -> RunLog:
    """Read a run log, also one cut short by a crash of its writer.

    Parameters
    ----------
    path : str or Path
        A file written by :class:`RunLogWriter` or :func:`write_trajectory_log`.

    Returns
    -------
    RunLog
        Everything up to the last complete record; ``complete`` tells whether the writer
        finished.

    Raises
    ------
    RunLogError
        If the file is missing, not a run log, or its header is unreadable.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise RunLogError(str(p), f"cannot read: {exc}") from exc
    if len(raw) < _PREAMBLE.size:
        raise RunLogError(str(p), f"only {len(raw)} bytes; not a run log")
    magic, version = _PREAMBLE.unpack_from(raw)
    if magic != MAGIC:
        raise RunLogError(str(p), f"starts with {magic!r}, expected {MAGIC!r}")
    if version != FORMAT_VERSION:
        raise RunLogError(str(p), f"format version {version}; this reader knows {FORMAT_VERSION}")
    records, discarded = _read_records(raw[_PREAMBLE.size :], p)
    if not records or records[0][0] is not RecordKind.HEADER:
        raise RunLogError(str(p), "no header record")
    header = json.loads(records[0][1])
    columns = tuple(Column(**c) for c in header["columns"])
    n_cols = len(columns)
    blocks: list[NDArray[np.float64]] = []
    events: list[RunLogEvent] = []
    summary: Mapping[str, Any] | None = None
    for kind, body in records[1:]:
        if kind is RecordKind.CHUNK:
            (n_rows,) = _ROWS.unpack_from(body)
            values = np.frombuffer(body, dtype="<f8", offset=_ROWS.size)
            if values.size != n_rows * n_cols:
                raise RunLogError(str(p), f"chunk of {values.size} values for {n_rows} rows")
            blocks.append(values.reshape(n_rows, n_cols))
        elif kind is RecordKind.EVENT:
            ev = json.loads(body)
            events.append(RunLogEvent(float(ev["t"]), str(ev["kind"]), ev.get("detail", {})))
        elif kind is RecordKind.FOOTER:
            summary = json.loads(body)
    data = np.concatenate(blocks) if blocks else np.empty((0, n_cols))
    complete = summary is not None and discarded == 0 and records[-1][0] is RecordKind.FOOTER
    if not complete:
        _log.info("%s: incomplete run log (%d trailing bytes discarded)", p, discarded)
    return RunLog(
        path=p,
        columns=columns,
        data=data.astype(float, copy=True),
        config=MappingProxyType(header.get("config", {})),
        handshake=MappingProxyType(header.get("handshake", {})),
        meta=MappingProxyType(header.get("meta", {})),
        events=tuple(events),
        summary=summary,
        complete=complete,
        discarded_bytes=discarded,
    )


def _trajectory_block(
    trajectory: Any, attr: str, names_attr: str, n_t: int
) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    values = getattr(trajectory, attr, None)
    names = tuple(getattr(trajectory, names_attr, ()) or ())
    if values is None:
        return (), np.empty((n_t, 0))
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(n_t, -1) if arr.size else np.empty((n_t, 0))
    if arr.shape[0] != n_t:
        raise ValueError(
            f"trajectory.{attr} must have one row per time point ({n_t}); got shape {arr.shape}"
        )
    if not names:
        names = tuple(f"{attr}{i}" for i in range(arr.shape[1]))
    if len(names) != arr.shape[1]:
        raise ValueError(
            f"trajectory.{names_attr} has {len(names)} names for {arr.shape[1]} columns of {attr}"
        )
    return names, arr


def _event_fields(ev: Any) -> tuple[float, str, Any]:
    """``(t, kind, detail)`` of a trajectory event (a dataclass such as a stick-slip event)."""
    t = float(getattr(ev, "t", getattr(ev, "time", math.nan)))
    kind = getattr(ev, "kind", type(ev).__name__)
    kind = getattr(kind, "name", str(kind))
    names = getattr(ev, "__dataclass_fields__", {})
    detail = {k: getattr(ev, k) for k in names if k not in ("t", "kind")} or {"text": str(ev)}
    return t, str(kind), detail


def write_trajectory_log(trajectory: Any, path: str | os.PathLike[str]) -> Path:
    """Write a simulated :class:`plants.Trajectory` as a run log.

    Parameters
    ----------
    trajectory : plants.Trajectory
        Anything with ``t`` (shape ``(n,)``, [s]) and ``x``, ``u``, ``y``, ``d`` arrays of ``n``
        rows, with ``state_names``, ``input_names``, ``output_names``, ``disturbance_names``,
        ``meta`` (mapping) and ``events`` where available.
    path : str or Path
        File to write.

    Returns
    -------
    Path
        The written file, readable by :func:`load_run_log` like a rig run's log.

    Raises
    ------
    ValueError
        If the arrays do not have one row per time point.
    """
    t = np.asarray(trajectory.t, dtype=float).reshape(-1)
    n_t = t.size
    blocks: list[tuple[str, tuple[str, ...], NDArray[np.float64]]] = [
        ("t", ("t",), t.reshape(-1, 1))
    ]
    for group, attr, names_attr in (
        ("x", "x", "state_names"),
        ("u", "u", "input_names"),
        ("y", "y", "output_names"),
        ("d", "d", "disturbance_names"),
    ):
        names, arr = _trajectory_block(trajectory, attr, names_attr, n_t)
        blocks.append((group, names, arr))
    requested = getattr(trajectory, "u_requested", None)
    if requested is not None:  # the controller's command before actuator saturation
        u_names = blocks[2][1]
        _, arr = _trajectory_block(trajectory, "u_requested", "input_names", n_t)
        blocks.append(("aux", tuple(f"{n}_requested" for n in u_names), arr))
    meta = dict(getattr(trajectory, "meta", None) or {})
    columns = [Column(n, g, "s" if g == "t" else "") for g, names, _ in blocks for n in names]
    rows = np.hstack([arr for _, _, arr in blocks])
    with RunLogWriter(
        path, columns, config={"source": "simulation"}, meta=meta, chunk_rows=4096
    ) as writer:
        writer.append_rows(rows)
        for ev in getattr(trajectory, "events", ()) or ():
            writer.event(*_event_fields(ev))
    return Path(path)
