"""The real-time runner: a Controller against a rig (or the emulator) over a serial link.

:func:`run` does the handshake, arms the device, then runs the control loop at fixed absolute
deadlines (:class:`hw_io.realtime.DeadlineClock`) with the garbage collector out of the way and
``SCHED_FIFO``/CPU affinity when permitted (:func:`hw_io.realtime.realtime_context`). Each tick:

1. **read** every frame that arrived; take the newest sensor sample;
2. **update** ``u = controller.step(t, y)``, checked by :func:`controllers.checked_command`;
3. **write** the :class:`hw_io.messages.ActuatorCommand`, and append a row to the run log.

An overrun is counted (``deadline_misses``) and its deadlines skipped, never caught up.
Before arming, the controller is warmed up on a disarmed sample and reset
(:attr:`RunOptions.warmup_steps`). A due log chunk is written after a tick, in its slack,
never inside it; a late sample is waited for by polling, never by blocking.

The host log has, per processed sample, the tick's timing beside ``y`` and ``u`` (all [s] on
the monotonic clock unless a count): ``aux.lateness`` (wake-up after the deadline),
``aux.read`` (reading, and waiting for a late sample), ``aux.work`` (controller update and
command write), ``aux.cpu`` and ``aux.run_delay`` (the loop thread's CPU time and run-queue
wait from wake-up to the command written, :class:`hw_io.realtime.ThreadProbe`),
``aux.page_faults``, ``aux.preemptions`` and ``aux.sleeps`` (counts in the same span: faults,
involuntary and voluntary context switches; the loop never sleeps there on purpose, so a
sleep is a system call that blocked), ``aux.end`` (the row's
completion after the deadline: past one period, the tick overran) and ``aux.log_io`` (the log
write done after the previous tick, 0 if none).
Host-side safety: rig silence (no sample for ``silence_timeout_s``), a lost link, a device fault,
a device that stops answering heartbeats (:mod:`hw_io.heartbeat`; samples may still flow), a
controller exception, a non-finite or out-of-range command, or SIGINT/SIGTERM ⇒ zero command,
disarm, and an orderly stop whose reason is in :class:`RunSummary`. A non-finite command is never
sent. Run this in its own process (``frictionlab run``), away from plotting and viewers.
"""

from __future__ import annotations

import contextlib
import enum
import logging
import math
import signal
import threading
import time
from array import array
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from controllers import Controller, NonFiniteCommand, checked_command
from hw_io.errors import LinkClosed, RigLinkError, WatchdogTooShort
from hw_io.heartbeat import DEVICE_UNRESPONSIVE_TIMEOUT_S
from hw_io.messages import DeviceFlags, FaultCode, FaultReport, Hello, SensorSample
from hw_io.protocol import Frame
from hw_io.realtime import (
    DeadlineClock,
    RealtimeReport,
    RealtimeSettings,
    ThreadProbe,
    realtime_context,
)
from hw_io.runlog import Column, RunLogWriter
from hw_io.session import RigSession
from hw_io.soft_limits import describe_soft_limit, soft_limit_of_fault
from hw_io.transport import ByteChannel, SerialLink

_log = logging.getLogger(__name__)

#: Timing columns at the start of every host-log row (t ... log_io), before y and u.
_N_TIMING = 14


class StopReason(enum.Enum):
    """Why a run ended."""

    COMPLETED = "completed"
    INTERRUPTED = "interrupted"
    RIG_SILENT = "rig_silent"
    LINK_LOST = "link_lost"
    DEVICE_FAULT = "device_fault"
    DEVICE_UNRESPONSIVE = "device_unresponsive"
    CONTROLLER_ERROR = "controller_error"
    NON_FINITE_COMMAND = "non_finite_command"
    COMMAND_OUT_OF_RANGE = "command_out_of_range"


class OutOfRange(enum.Enum):
    """What the host does with a command outside the actuator range of the handshake."""

    STOP = "stop"
    CLIP = "clip"


@dataclass(frozen=True)
class RunOptions:
    """Options of :func:`run`.

    Attributes
    ----------
    duration_s : float
        Run length [s] from the first control tick.
    rate_hz : float or None
        Loop rate [Hz]; default ``1 / controller.sample_time`` (they must agree).
    silence_timeout_s : float or None
        Stop if no sensor sample arrives for this long [s]; default
        ``max(5 / device_rate, 0.02)``.
    out_of_range : OutOfRange or str
        Stop (default) or clip when a command leaves the actuator range; ``"stop"`` and
        ``"clip"`` are coerced to the enum, anything else is a ``ValueError``.
    realtime : RealtimeSettings
        Scheduler, affinity and GC settings for the loop.
    phase_s : float or None
        Control ticks are placed this long after a sample's arrival [s] (default 40 % of a
        period), so each tick finds a fresh sample.
    handshake_timeout_s, arm_timeout_s : float
        Timeouts of the start-up exchanges [s].
    expected_rig : str or None
        Refuse a device announcing another rig.
    log_path : str or None
        Run log to write as the run goes (:mod:`hw_io.runlog`).
    config : mapping
        Configuration stored in the log header (controller name, parameters, ...).
    warmup_steps : int
        Before arming, the controller is stepped this many times on a (disarmed) sample and
        then reset, so first-call costs (solver set-up, caches: 1.7 ms against 0.4 ms for the
        pendulum MPC's later steps) land before the measured run, not in its first tick.
        Its commands are discarded; 0 skips the warm-up.
    """

    duration_s: float = 10.0
    rate_hz: float | None = None
    silence_timeout_s: float | None = None
    out_of_range: OutOfRange = OutOfRange.STOP
    realtime: RealtimeSettings = field(default_factory=RealtimeSettings)
    phase_s: float | None = None
    handshake_timeout_s: float = 2.0
    arm_timeout_s: float = 1.0
    expected_rig: str | None = None
    log_path: str | None = None
    config: Mapping[str, Any] = field(default_factory=dict)
    warmup_steps: int = 10

    def __post_init__(self) -> None:
        # A str ("stop", "clip": what a config file or the CLI holds) is coerced; anything else
        # is refused here, never compared later with ``is OutOfRange.STOP`` and found false
        # (which would clip a command the user asked to stop on).
        object.__setattr__(self, "out_of_range", _out_of_range(self.out_of_range))
        if not isinstance(self.realtime, RealtimeSettings):
            raise TypeError(
                "realtime: expected a hw_io.RealtimeSettings; got "
                f"{self.realtime!r} ({type(self.realtime).__name__})"
            )
        if not isinstance(self.config, Mapping):
            raise TypeError(
                f"config: expected a mapping; got {self.config!r} ({type(self.config).__name__})"
            )
        if not (
            isinstance(self.warmup_steps, int)
            and not isinstance(self.warmup_steps, bool)
            and self.warmup_steps >= 0
        ):
            raise ValueError(f"warmup_steps must be an int >= 0; got {self.warmup_steps!r}")
        _check_seconds("duration_s", self.duration_s)
        if self.rate_hz is not None and not (
            _is_real(self.rate_hz) and math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 20_000
        ):
            raise ValueError(f"rate_hz must be in (0, 20000] Hz; got {self.rate_hz!r}")
        if self.silence_timeout_s is not None:
            _check_seconds("silence_timeout_s", self.silence_timeout_s)
        _check_seconds("handshake_timeout_s", self.handshake_timeout_s)
        _check_seconds("arm_timeout_s", self.arm_timeout_s)
        if self.expected_rig is not None and not (
            isinstance(self.expected_rig, str) and 0 < len(self.expected_rig.encode("utf-8")) <= 255
        ):
            # Compared with the Hello's rig name, a str8 field: any other value can never match.
            raise ValueError(
                "expected_rig must be None or a rig name of 1 to 255 UTF-8 bytes (as a device's "
                f"Hello announces it); got {self.expected_rig!r}"
            )
        if self.phase_s is not None:
            _check_seconds("phase_s", self.phase_s, allow_zero=True)
            if self.rate_hz is not None:
                check_phase(self.phase_s, 1.0 / self.rate_hz)


def _out_of_range(value: object) -> OutOfRange:
    """``value`` as an :class:`OutOfRange` (the enum or its value); ``ValueError`` otherwise.

    Examples
    --------
    >>> _out_of_range("clip")
    <OutOfRange.CLIP: 'clip'>
    >>> _out_of_range("Stop")
    Traceback (most recent call last):
    ...
    ValueError: out_of_range: expected 'stop' or 'clip' (or hw_io.OutOfRange); got 'Stop'
    """
    if isinstance(value, OutOfRange):
        return value
    if isinstance(value, str):
        with contextlib.suppress(ValueError):
            return OutOfRange(value)
    expected = " or ".join(repr(m.value) for m in OutOfRange)
    raise ValueError(f"out_of_range: expected {expected} (or hw_io.OutOfRange); got {value!r}")


def _is_real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_seconds(name: str, value: object, *, allow_zero: bool = False) -> None:
    """Raise ``ValueError`` unless ``value`` is a finite real > 0 (>= 0 with ``allow_zero``)."""
    ok = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value >= 0 if allow_zero else value > 0)
    )
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number of seconds {bound}; got {value!r}")


def check_phase(phase_s: float, period_s: float) -> None:
    """Raise ``ValueError`` unless ``0 <= phase_s < period_s`` (the tick's offset in a period).

    Examples
    --------
    >>> check_phase(0.0008, 0.002)
    >>> check_phase(0.002, 0.002)
    Traceback (most recent call last):
    ...
    ValueError: phase_s must be in [0, period) = [0, 0.002) s; got 0.002
    """
    if not 0 <= phase_s < period_s:
        raise ValueError(f"phase_s must be in [0, period) = [0, {period_s:g}) s; got {phase_s!r}")


@dataclass(frozen=True)
class RunSummary:
    """End-of-run summary.

    Attributes
    ----------
    samples : int
        Sensor samples the controller processed.
    deadline_misses : int
        Deadlines skipped because an iteration overran.
    lateness_p50_us, lateness_p99_us : float
        Median and 99th percentile of the wake-up lateness after each deadline [µs].
    crc_errors, resyncs, seq_gaps : int
        Receive statistics of the link (:class:`hw_io.protocol.DecoderStats`).
    faults : tuple of str
        Device fault codes reported during the run.
    stop_reason : StopReason
        Why the run ended.
    stop_detail : str
        Human-readable detail of the stop.
    ticks : int
        Control ticks served.
    ticks_without_sample : int
        Ticks at which no new sample arrived in time (no command sent): within 30 % of a
        period, and early enough that the tick's recent peak work still ends before the next
        deadline.
    samples_waited_for : int
        Ticks whose sample arrived after the tick but in time.
    samples_superseded : int
        Samples that arrived but were replaced by a newer one before a tick used them.
    commands_sent : int
        Actuator commands sent (the final zero command not included).
    heartbeats_sent, heartbeats_answered : int
        Host heartbeats sent and device heartbeats received, handshake to stop.
    duration_s : float
        Time from the first tick to the stop [s].
    rate_hz : float
        Loop rate [Hz].
    realtime : RealtimeReport
        What the real-time settings obtained.
    log_path : str or None
        The run log.
    """

    samples: int
    deadline_misses: int
    lateness_p50_us: float
    lateness_p99_us: float
    crc_errors: int
    resyncs: int
    seq_gaps: int
    faults: tuple[str, ...]
    stop_reason: StopReason
    stop_detail: str
    ticks: int
    ticks_without_sample: int
    samples_waited_for: int
    samples_superseded: int
    commands_sent: int
    heartbeats_sent: int
    heartbeats_answered: int
    duration_s: float
    rate_hz: float
    realtime: RealtimeReport
    log_path: str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (enums by value)."""
        d = asdict(self)
        d["stop_reason"] = self.stop_reason.value
        d["faults"] = list(self.faults)
        d["realtime"]["affinity"] = (
            None if self.realtime.affinity is None else sorted(self.realtime.affinity)
        )
        d["realtime"]["notes"] = list(self.realtime.notes)
        return d


class _Stop(Exception):
    """Internal: leave the loop with a reason."""

    def __init__(self, reason: StopReason, detail: str) -> None:
        self.reason = reason
        self.detail = detail
        super().__init__(detail)


@contextlib.contextmanager
def _stop_signals(flag: threading.Event) -> Iterator[None]:
    """Turn SIGINT/SIGTERM into ``flag`` for the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum: int, _frame: object) -> None:
        flag.set()

    for s in previous:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


class _TimestampUnwrapper:
    """Unwrap the 32-bit µs device timestamps into seconds."""

    def __init__(self) -> None:
        self._last: int | None = None
        self._offset = 0

    def __call__(self, stamp_us: int) -> float:
        if self._last is not None and stamp_us < self._last and self._last - stamp_us > 2**31:
            self._offset += 2**32
        self._last = stamp_us
        return (stamp_us + self._offset) * 1e-6


#: Log-linear bins of :class:`NsSeries`: 1 ns wide below 1024 ns, then 512 per octave (each
#: at most 1/512 = 0.2 % of its lower bound wide), up to 2**44 ns (4.9 h).
_SUB_BITS = 9
_SUB = 1 << _SUB_BITS
_MAX_SHIFT = 34
_N_BINS = 2 * _SUB + _MAX_SHIFT * _SUB


def _bin_lower_bounds_ns() -> np.ndarray:
    """Lower bound [ns] of every bin of :class:`NsSeries`, increasing, shape (``_N_BINS``,)."""
    shifts = np.arange(1, _MAX_SHIFT + 1, dtype=np.int64)[:, None]
    mantissas = np.arange(_SUB, 2 * _SUB, dtype=np.int64)[None, :]
    return np.concatenate([np.arange(2 * _SUB, dtype=np.int64), (mantissas << shifts).ravel()])


class NsSeries:
    """Integer nanosecond values in bounded memory, preallocated so that appending never allocates.

    The first ``exact_capacity`` values (``capacity`` clamped to ``[min_exact, max_exact]``)
    are stored as they are; later ones go into a histogram of log-linear bins: 1 ns wide below
    1.024 µs, then 512 per octave, so a bin is at most 0.2 % of its value wide, up to 2**44 ns
    (4.9 h; beyond: an overflow count). The maximum is kept exactly. Memory is at most
    ``8 × (max_exact + 18432)`` bytes (1.2 MB by default) whatever the number of values, so a
    run of any duration fits.

    Percentiles follow :func:`numpy.percentile` (linear interpolation between order
    statistics): exact while every value is stored; past that, each order statistic is its
    bin's lower bound (exact below 1.024 µs, at most 0.2 % low above) and one in the overflow
    is reported as the maximum (an upper bound).

    Parameters
    ----------
    capacity : int
        Values expected (e.g. ``duration × rate``).
    min_exact, max_exact : int
        Bounds of the exact store [values].

    Examples
    --------
    >>> s = NsSeries(2)
    >>> for v in (3_000, 1_000, 2_000):
    ...     s.append(v)
    >>> len(s), s.percentile_us(50)
    (3, 2.0)
    >>> h = NsSeries(0, min_exact=1, max_exact=1)  # one exact slot, the rest binned
    >>> for v in (3_000, 1_000, 2_001):  # 2_001 ns is binned to [2_000, 2_004)
    ...     h.append(v)
    >>> h.percentile_us(50), h.max_us
    (2.0, 3.0)
    """

    def __init__(self, capacity: int, *, min_exact: int = 4096, max_exact: int = 1 << 17) -> None:
        n_exact = min(max(int(capacity), int(min_exact)), int(max_exact))
        if n_exact < 1:
            raise ValueError(f"the exact store must hold >= 1 value; got {n_exact}")
        # array * n builds the buffer in place (array("q", bytes(8n)) needs 16n transiently).
        self._values = array("q", [0]) * n_exact
        self._bins = array("q", [0]) * _N_BINS
        self._n = 0
        self._overflow = 0
        self._max_ns = 0

    def append(self, value_ns: int) -> None:
        """Add one value [ns] (>= 0; a negative value counts as 0 once binned)."""
        i = self._n
        self._n = i + 1
        if value_ns > self._max_ns:
            self._max_ns = value_ns
        if i < len(self._values):
            self._values[i] = value_ns
        elif value_ns < 2 * _SUB:
            self._bins[value_ns if value_ns > 0 else 0] += 1
        else:
            shift = value_ns.bit_length() - _SUB_BITS - 1
            if shift > _MAX_SHIFT:
                self._overflow += 1
            else:
                self._bins[shift * _SUB + (value_ns >> shift)] += 1

    def __len__(self) -> int:
        return self._n

    @property
    def exact(self) -> bool:
        """Whether every value is stored (percentiles are then exact)."""
        return self._n <= len(self._values)

    @property
    def overflow(self) -> int:
        """Binned values at or above 2**44 ns (their percentiles are reported as the max)."""
        return self._overflow

    @property
    def nbytes(self) -> int:
        """Memory of the preallocated buffers [bytes] (fixed at construction)."""
        return (len(self._values) + len(self._bins)) * self._values.itemsize

    @property
    def max_us(self) -> float:
        """The largest value [µs] (exact); NaN when empty."""
        return self._max_ns * 1e-3 if self._n else math.nan

    def percentile_us(self, q: float) -> float:
        """The ``q``-th percentile (linear interpolation) [µs]; NaN when empty."""
        if not 0 <= q <= 100:
            raise ValueError(f"q must be in [0, 100]; got {q!r}")
        if not self._n:
            return math.nan
        n_stored = min(self._n, len(self._values))
        stored = np.frombuffer(self._values, dtype=np.int64, count=n_stored)
        if self.exact:
            return float(np.percentile(stored, q) * 1e-3)
        # Every value binned: the stored ones added to the histogram of the later ones.
        bounds = _bin_lower_bounds_ns()
        below = stored[stored < (1 << (_MAX_SHIFT + _SUB_BITS + 1))]
        index = np.searchsorted(bounds, np.clip(below, 0, None), side="right") - 1
        counts = np.frombuffer(self._bins, dtype=np.int64).copy()
        counts += np.bincount(index, minlength=_N_BINS)
        cum = np.cumsum(counts)  # the values above cum[-1] are the overflow
        rank = (self._n - 1) * q / 100.0
        lo = math.floor(rank)
        hi = min(lo + 1, self._n - 1)

        def order_statistic_ns(k: int) -> float:
            b = int(np.searchsorted(cum, k, side="right"))
            return float(bounds[b]) if b < _N_BINS else float(self._max_ns)

        v_lo = order_statistic_ns(lo)
        return (v_lo + (rank - lo) * (order_statistic_ns(hi) - v_lo)) * 1e-3


def run(
    controller: Controller, link: ByteChannel | str, options: RunOptions | None = None
) -> RunSummary:
    """Run ``controller`` against the rig on ``link`` until done or a safety stop.

    Parameters
    ----------
    controller : Controller
        Sampled control law; ``y`` and ``u`` follow the handshake's sensor/actuator order.
    link : ByteChannel or str
        An open link, or a port path / pyserial URL to open (and close afterwards).
    options : RunOptions, optional
        Duration, rate, safety, real-time and log options.

    Returns
    -------
    RunSummary
        Counts, lateness percentiles and the stop reason.

    Raises
    ------
    LinkTimeout, HandshakeMismatch, DeviceFault
        If the handshake or arming fails (nothing was commanded); ``DeviceFault`` when the
        device refuses to arm (e.g. a soft limit is violated).
    TypeError
        If ``controller`` does not follow the Controller protocol (``reset``, ``step``, a
        ``sample_time`` > 0) or ``options`` is not a :class:`RunOptions`; checked before the
        link is opened.
    WatchdogTooShort
        If ``WATCHDOG_MARGIN_PERIODS`` loop periods exceed the device's command watchdog (its
        Hello's ``watchdog_timeout_s``): refused after the handshake, before arming.
    ValueError
        If the controller's sample time disagrees with ``rate_hz`` or its sizes with the rig.

    Examples
    --------
    ::

        from frictionlab.controller_registry import build_controller
        from hw_io import EmulatorConfig, EmulatorProcess, RunOptions, run

        with EmulatorProcess(EmulatorConfig("pendulum", rate_hz=500)) as emu:
            lqg = build_controller("pendulum-lqg", sample_time_s=0.002)
            summary = run(lqg, emu.port, RunOptions(duration_s=5, log_path="run.fllog"))
        print(summary.stop_reason, summary.lateness_p99_us)
    """
    _check_controller(controller)  # before a port is opened: nothing to undo
    opts = RunOptions() if options is None else options
    if not isinstance(opts, RunOptions):
        raise TypeError(f"options: expected a hw_io.RunOptions or None; got {type(opts).__name__}")
    if isinstance(link, str):
        with SerialLink(link) as opened:
            return run(controller, opened, opts)
    rate_hz = opts.rate_hz or 1.0 / float(controller.sample_time)
    if not math.isclose(float(controller.sample_time), 1.0 / rate_hz, rel_tol=1e-6):
        raise ValueError(
            f"controller.sample_time is {controller.sample_time} s but the loop runs at "
            f"{rate_hz:g} Hz ({1.0 / rate_hz:g} s); design the controller for the loop rate"
        )
    if opts.phase_s is not None:
        check_phase(opts.phase_s, 1.0 / rate_hz)  # before the handshake: nothing armed yet
    session = RigSession(link)
    hello = session.handshake(timeout_s=opts.handshake_timeout_s, expected_rig=opts.expected_rig)
    check_watchdog_margin(hello, 1.0 / rate_hz)  # before the log is opened and the rig armed
    loop = _ControlLoop(controller, session, hello, rate_hz, opts)
    return loop.run()


#: Loop periods the device's command watchdog must cover for :func:`run` to arm it: a tick
#: whose sample is late sends no command (``ticks_without_sample``) and an overrun skips a
#: deadline, so two periods without a command happen in normal operation; a shorter watchdog
#: would trip on them.
WATCHDOG_MARGIN_PERIODS = 2.0


def check_watchdog_margin(hello: Hello, period_s: float) -> None:
    """Raise :class:`hw_io.errors.WatchdogTooShort` if the device's watchdog cannot be fed.

    Requires ``WATCHDOG_MARGIN_PERIODS × period_s <= hello.watchdog_timeout_s`` (to 1 ppm: the
    Hello carries whole microseconds).

    Parameters
    ----------
    hello : Hello
        The device's handshake (its ``watchdog_timeout_s`` [s]).
    period_s : float
        The loop period [s].

    Examples
    --------
    >>> from hw_io.messages import Hello
    >>> hello = Hello(1, 0, "pendulum", 500.0, 0.006, (), ())
    >>> check_watchdog_margin(hello, 0.002)  # 2 x 2 ms <= 6 ms
    >>> check_watchdog_margin(hello, 0.004)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    hw_io.errors.WatchdogTooShort: loop period 4 ms (250 Hz) is too long for the device's command watchdog of 6 ms (rig 'pendulum'): ...
    """
    margin = WATCHDOG_MARGIN_PERIODS
    if margin * period_s > hello.watchdog_timeout_s * (1.0 + 1e-6):
        raise WatchdogTooShort(hello.rig, period_s, hello.watchdog_timeout_s, margin)


def _check_controller(controller: object) -> None:
    """Raise unless ``controller`` follows the Controller protocol (``TypeError``; a
    ``sample_time`` that is not finite and > 0: ``ValueError``).

    It needs ``reset()``, ``step(t, y)`` and a ``sample_time`` that is a finite number of
    seconds > 0 (as :func:`plants.simulate` checks), so a wrong object is refused before the
    link is opened instead of failing with an ``AttributeError`` in the middle of the start-up.
    """
    expected = (
        "an object following the controllers.Controller protocol (sample_time [s], reset(), "
        "step(t, y))"
    )
    what = type(controller).__name__
    for attr in ("reset", "step"):
        if not callable(getattr(controller, attr, None)):
            raise TypeError(f"controller: expected {expected}; {what} has no method {attr}()")
    if not hasattr(controller, "sample_time"):
        raise TypeError(f"controller: expected {expected}; {what} has no 'sample_time'")
    ts = controller.sample_time  # type: ignore[attr-defined]
    if not (_is_real(ts) or isinstance(ts, np.floating)):
        raise TypeError(
            f"controller: {what}.sample_time must be a number of seconds; got {ts!r} "
            f"({type(ts).__name__})"
        )
    if not (math.isfinite(ts) and ts > 0):
        raise ValueError(
            f"controller: {what}.sample_time must be a finite number of seconds > 0; got {ts!r}"
        )


class _ControlLoop:
    """State of one run: the controller, the session, counters, the log writer."""

    def __init__(
        self,
        controller: Controller,
        session: RigSession,
        hello: Hello,
        rate_hz: float,
        opts: RunOptions,
    ) -> None:
        self.controller = controller
        self.session = session
        self.hello = hello
        self.opts = opts
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz
        self.name = str(getattr(controller, "name", type(controller).__name__))
        self.n_u, self.n_y = len(hello.actuators), len(hello.sensors)
        for attr, expected in (("n_inputs", self.n_u), ("n_outputs", self.n_y)):
            value = getattr(controller, attr, None)
            if value is not None and int(value) != expected:
                raise ValueError(
                    f"controller {self.name} has {attr}={value} but rig {hello.rig!r} has {expected}"
                )
        if not math.isclose(hello.sample_rate_hz, rate_hz, rel_tol=1e-6):
            _log.warning(
                "device samples at %g Hz, loop runs at %g Hz", hello.sample_rate_hz, rate_hz
            )
        self.lo = np.array([c.lo for c in hello.actuators])
        self.hi = np.array([c.hi for c in hello.actuators])
        # (lo, hi) per actuator as Python floats: the per-tick range test runs on floats.
        self.ranges = tuple(zip(self.lo.tolist(), self.hi.tolist(), strict=True))
        self.silence_s = opts.silence_timeout_s or max(5.0 / hello.sample_rate_hz, 0.02)
        self.phase_s = self.period_s * 0.4 if opts.phase_s is None else opts.phase_s
        self.late_wait_s = 0.3 * self.period_s
        self.period_ns = round(self.period_s * 1e9)
        # The tick's work (update + write + log) seen recently: a peak that decays by 1/256 per
        # tick, so a late sample is waited for only while its work still fits before the next
        # deadline (a sample that cannot is used at the next tick instead of causing an overrun).
        self.work_peak_ns = 0
        self.log_io_ns = 0
        self.margin_ns = round(0.05 * self.period_ns)
        self.writer = self._open_log()
        self.row = np.zeros(_N_TIMING + self.n_y + self.n_u)
        # One lateness per deadline waited for, preallocated (appending never allocates) and
        # bounded (exact for runs up to 2**17 ticks, then 0.2 % bins: 1.2 MB for any duration).
        self.lateness_ns = NsSeries(math.ceil(opts.duration_s * rate_hz) + 16)
        self.faults: list[str] = []
        self.counts = {"samples": 0, "no_sample": 0, "superseded": 0, "commands": 0, "waited": 0}
        self.unwrap = _TimestampUnwrapper()
        self.clock = DeadlineClock(self.period_s, spin_s=opts.realtime.spin_s)
        # Per-tick CPU time, run-queue delay, page faults and preemptions of this thread (the
        # one that runs the loop), so the log tells why a slow tick was slow.
        self.probe = ThreadProbe()
        self.start_ns = time.monotonic_ns()
        self.last_sample_ns = self.start_ns
        self.t_dev0 = 0.0

    def _open_log(self) -> RunLogWriter | None:
        if self.opts.log_path is None:
            return None
        columns = [
            Column("t", "t", "s"),
            Column("t_device", "aux", "s"),
            Column("lateness", "aux", "s"),
            Column("read", "aux", "s"),
            Column("work", "aux", "s"),
            Column("seq", "aux"),
            Column("flags", "aux"),
            Column("cpu", "aux", "s"),
            Column("run_delay", "aux", "s"),
            Column("page_faults", "aux"),
            Column("preemptions", "aux"),
            Column("sleeps", "aux"),
            Column("end", "aux", "s"),
            Column("log_io", "aux", "s"),
            *(Column(c.name, "y", c.unit) for c in self.hello.sensors),
            *(Column(c.name, "u", c.unit) for c in self.hello.actuators),
        ]
        config = {
            "controller": self.name,
            "rate_hz": self.rate_hz,
            "duration_s": self.opts.duration_s,
            "silence_timeout_s": self.silence_s,
            "out_of_range": self.opts.out_of_range.value,
            "realtime": asdict(self.opts.realtime),
            **dict(self.opts.config),
        }
        return RunLogWriter(
            self.opts.log_path,
            columns,
            config=config,
            handshake=asdict(self.hello),
            meta={"side": "host", "rig": self.hello.rig},
            auto_flush=False,  # chunks are written between ticks (_flush_log)
        )

    def run(self) -> RunSummary:
        """Arm, loop until the end or a stop, stop safely, summarise."""
        reason, detail = StopReason.COMPLETED, "duration reached"
        stop_flag = threading.Event()
        rt_report = RealtimeReport(False, None, False, ())
        armed = stopped = False
        self.controller.reset()
        try:
            self._warm_up()
            with _stop_signals(stop_flag), realtime_context(self.opts.realtime) as rt_report:
                # Arm inside the real-time context: the GC freeze and scheduler change happen
                # before the device's watchdog starts counting.
                first = self.session.arm(timeout_s=self.opts.arm_timeout_s)
                armed = True
                self.t_dev0 = self.unwrap(first.timestamp_us)
                self.start_ns = time.monotonic_ns() + round(self.phase_s * 1e9)
                self.last_sample_ns = time.monotonic_ns()
                self.clock.deadline_ns = self.start_ns
                end_ns = self.start_ns + round(self.opts.duration_s * 1e9)
                if self.writer is not None:
                    self.writer.event(0.0, "armed", device_time_s=self.t_dev0)
                try:
                    self._loop(end_ns, stop_flag)
                finally:
                    # Still inside the real-time context: leaving it (munlockall, the GC back
                    # on) can take tens of ms, longer than the device's watchdog.
                    _safe_stop(self.session, self.n_u)
                    stopped = True
        except _Stop as stop:
            reason, detail = stop.reason, stop.detail
        except RigLinkError as exc:
            if not armed:
                if self.writer is not None:
                    self.writer.close({"stop_reason": "arm_failed", "stop_detail": str(exc)})
                raise
            reason, detail = StopReason.LINK_LOST, str(exc)
        finally:
            self.probe.close()
            if not stopped:
                _safe_stop(self.session, self.n_u)
        return self._summarise(reason, detail, rt_report)

    def _warm_up(self) -> None:
        """Call the controller's optional ``warm_up()``, then step it on a disarmed sample
        ``warmup_steps`` times and reset it.

        Nothing is sent. Runs before the real-time context, so the GC freeze that follows
        also covers what the first calls allocated.
        """
        build = getattr(self.controller, "warm_up", None)
        if callable(build):
            # Parts the controller builds lazily (the MPC's sparse peer) are built here, off
            # the clock, even with warmup_steps = 0 (Controller protocol's optional warm_up()).
            try:
                build()
            except Exception as exc:
                raise _Stop(
                    StopReason.CONTROLLER_ERROR,
                    f"{self.name}.warm_up raised {exc!r} (before arming)",
                ) from exc
        n = self.opts.warmup_steps
        if n == 0:
            return
        frame = self.session.wait_for(
            lambda f: isinstance(f.message, SensorSample),
            timeout_s=self.opts.arm_timeout_s,
            what="sensor sample (controller warm-up)",
        )
        assert isinstance(frame.message, SensorSample)
        y = np.asarray(frame.message.values, dtype=float)
        for k in range(n):
            try:
                self.controller.step(k * self.period_s, y)
            except Exception as exc:
                raise _Stop(
                    StopReason.CONTROLLER_ERROR,
                    f"{self.name}.step raised {exc!r} during the warm-up (before arming)",
                ) from exc
        self.controller.reset()

    def _loop(self, end_ns: int, stop_flag: threading.Event) -> None:
        """Tick at every deadline until ``end_ns``; raises ``_Stop`` on a stop."""
        while True:
            late = self.clock.wait()
            now_ns = time.monotonic_ns()
            self.lateness_ns.append(late)
            if stop_flag.is_set():
                raise _Stop(StopReason.INTERRUPTED, "SIGINT/SIGTERM")
            if now_ns >= end_ns:
                return
            self._tick(now_ns, late)
            self.clock.advance()
            self._flush_log()

    def _flush_log(self) -> None:
        """Write a due log chunk after a tick, if the time to the next deadline allows.

        The write is done in the slack after the command, never inside a tick; when less
        than half a period is left it waits for a later tick (the writer buffers two chunks).
        Its duration goes into the next row (``aux.log_io``): a write that overran shows as
        that tick's late wake.
        """
        writer = self.writer
        if writer is None or not writer.flush_due:
            return
        start_ns = time.monotonic_ns()
        if self.clock.deadline_ns - start_ns < self.period_ns // 2:
            return
        writer.flush()
        self.log_io_ns = time.monotonic_ns() - start_ns

    def _tick(self, now_ns: int, late_ns: int) -> None:
        """Read → update → write for one deadline; raises ``_Stop`` on any safety stop."""
        t_ns = now_ns - self.start_ns
        usage0 = self.probe.read()
        frame = _newest_sample(self.session, self.faults, self.counts, self.writer, t_ns)
        unanswered_s = self.session.heartbeats.unanswered_s(now_ns)
        if unanswered_s > DEVICE_UNRESPONSIVE_TIMEOUT_S:
            raise _Stop(
                StopReason.DEVICE_UNRESPONSIVE,
                f"no heartbeat answer for {unanswered_s:.3f} s (limit "
                f"{DEVICE_UNRESPONSIVE_TIMEOUT_S:g} s) although samples "
                f"{'still arrive' if frame is not None else 'stopped too'}",
            )
        if frame is None:
            # A sample a little late (device jitter) is still used in this period, if there is
            # time left to answer it before the next deadline.
            wait_s = late_sample_wait_s(
                time.monotonic_ns(),
                next_deadline_ns=self.clock.deadline_ns + self.period_ns,
                work_peak_ns=self.work_peak_ns,
                margin_ns=self.margin_ns,
                late_wait_s=self.late_wait_s,
            )
            if wait_s > 0:
                frame = self._spin_for_sample(wait_s, t_ns)
                self.counts["waited"] += frame is not None
        if frame is None:
            silent_s = (now_ns - self.last_sample_ns) * 1e-9
            if silent_s > self.silence_s:
                raise _Stop(
                    StopReason.RIG_SILENT,
                    f"no sensor sample for {silent_s:.4f} s (limit {self.silence_s:g} s)",
                )
            self.counts["no_sample"] += 1
            return
        self.last_sample_ns = now_ns
        sample = frame.message
        assert isinstance(sample, SensorSample)
        if DeviceFlags.ARMED not in sample.flags or DeviceFlags.FAULT_LATCHED in sample.flags:
            raise _Stop(StopReason.DEVICE_FAULT, f"device state {sample.flags!r}")
        work_start_ns = time.monotonic_ns()
        t = self.unwrap(frame.timestamp_us) - self.t_dev0
        y = np.asarray(sample.values, dtype=float)
        u = self._command(t, y)
        self.session.command(u.tolist(), reply_to_seq=frame.seq)
        work_end_ns = time.monotonic_ns()
        usage = self.probe.read()
        self.counts["samples"] += 1
        self.counts["commands"] += 1
        if self.writer is not None:
            row = self.row
            row[:_N_TIMING] = (
                t_ns * 1e-9,
                t,
                late_ns * 1e-9,
                (work_start_ns - now_ns) * 1e-9,
                (work_end_ns - work_start_ns) * 1e-9,
                frame.seq,
                int(sample.flags),
                (usage.cpu_ns - usage0.cpu_ns) * 1e-9,
                (usage.run_delay_ns - usage0.run_delay_ns) * 1e-9,
                usage.page_faults - usage0.page_faults,
                usage.preemptions - usage0.preemptions,
                usage.sleeps - usage0.sleeps,
                (time.monotonic_ns() - self.clock.deadline_ns) * 1e-9,
                self.log_io_ns * 1e-9,
            )
            row[_N_TIMING : _N_TIMING + self.n_y] = y
            row[_N_TIMING + self.n_y :] = u
            self.writer.append(row)  # a copy into the buffer; chunks are written by _flush_log
            self.log_io_ns = 0
        self.work_peak_ns = decayed_peak_ns(self.work_peak_ns, time.monotonic_ns() - work_start_ns)

    def _spin_for_sample(self, wait_s: float, t_ns: int) -> Frame | None:
        """Poll without blocking for up to ``wait_s`` [s]; the sample, or ``None``.

        A busy wait on non-blocking reads, not ``select``: on a tty (pty or USB serial)
        ``select`` on an empty input first waits for the kernel worker that moves received
        bytes to the line discipline, a normal-priority thread that a loaded machine runs
        late — measured at about 1 ms on a loaded 2-vCPU VM, beyond the bounded wait and
        enough to overrun the tick. The ``TIOCINQ`` query of ``read_available`` never waits.
        """
        end_ns = time.monotonic_ns() + round(wait_s * 1e9)
        while time.monotonic_ns() < end_ns:
            frame = _newest_sample(self.session, self.faults, self.counts, self.writer, t_ns)
            if frame is not None:
                return frame
        return None

    def _command(self, t: float, y: np.ndarray) -> np.ndarray:
        """The controller's command, checked: finite, right size, inside the actuator range."""
        try:
            raw = self.controller.step(t, y)
        except NonFiniteCommand as exc:  # e.g. LTIController's NonFiniteControllerState
            raise _Stop(StopReason.NON_FINITE_COMMAND, f"{self.name}.step: {exc}") from exc
        except Exception as exc:
            raise _Stop(StopReason.CONTROLLER_ERROR, f"{self.name}.step raised {exc!r}") from exc
        try:
            u = checked_command(raw, self.n_u, source=self.name)
        except NonFiniteCommand as exc:
            raise _Stop(StopReason.NON_FINITE_COMMAND, str(exc)) from exc
        except ValueError as exc:
            raise _Stop(StopReason.CONTROLLER_ERROR, str(exc)) from exc
        # checked_command made u finite, so a comparison is false only for a real excursion.
        in_range = True
        for value, (lo, hi) in zip(u.tolist(), self.ranges, strict=True):
            in_range = in_range and lo <= value <= hi
        if not in_range:
            if self.opts.out_of_range is OutOfRange.STOP:
                raise _Stop(
                    StopReason.COMMAND_OUT_OF_RANGE,
                    f"{self.name} commanded {u.tolist()} outside "
                    f"[{self.lo.tolist()}, {self.hi.tolist()}]",
                )
            u = np.clip(u, self.lo, self.hi)
        return u

    def _summarise(self, reason: StopReason, detail: str, rt_report: RealtimeReport) -> RunSummary:
        stats = self.session.stats
        if reason is StopReason.COMPLETED and self.counts["samples"] == 0:
            # A run that never controlled anything did not complete, whatever the clock says.
            reason = StopReason.RIG_SILENT
            detail = (
                f"duration reached after {self.clock.ticks} tick(s) without one sensor sample "
                f"processed (no command sent)"
            )
        summary = RunSummary(
            samples=self.counts["samples"],
            deadline_misses=self.clock.missed,
            lateness_p50_us=self.lateness_ns.percentile_us(50),
            lateness_p99_us=self.lateness_ns.percentile_us(99),
            crc_errors=stats.crc_errors,
            resyncs=stats.resyncs,
            seq_gaps=stats.seq_gaps,
            faults=tuple(self.faults),
            stop_reason=reason,
            stop_detail=detail,
            ticks=self.clock.ticks,
            ticks_without_sample=self.counts["no_sample"],
            samples_waited_for=self.counts["waited"],
            samples_superseded=self.counts["superseded"],
            commands_sent=self.counts["commands"],
            heartbeats_sent=self.session.heartbeats.sent,
            heartbeats_answered=self.session.heartbeats.answered,
            duration_s=max(0.0, (time.monotonic_ns() - self.start_ns) * 1e-9),
            rate_hz=self.rate_hz,
            realtime=rt_report,
            log_path=self.opts.log_path,
        )
        level = logging.INFO if reason is StopReason.COMPLETED else logging.WARNING
        _log.log(level, "run stopped: %s (%s)", reason.value, detail)
        if self.writer is not None:
            self.writer.event(summary.duration_s, "stop", reason=reason.value, detail=detail)
            self.writer.close(summary.to_dict())
        return summary


def _newest_sample(
    session: RigSession,
    faults: list[str],
    counts: dict[str, int],
    writer: RunLogWriter | None,
    t_ns: int,
) -> Frame | None:
    """Read what arrived; return the newest sensor sample, raise ``_Stop`` on a device fault."""
    try:
        frames = session.poll()
    except LinkClosed as exc:
        raise _Stop(StopReason.LINK_LOST, str(exc)) from exc
    sample_frame = None
    for frame in frames:
        msg = frame.message
        if isinstance(msg, SensorSample):
            if sample_frame is not None:
                counts["superseded"] += 1
            sample_frame = frame
        elif isinstance(msg, FaultReport):
            faults.append(msg.code.name)
            if writer is not None:
                writer.event(
                    t_ns * 1e-9,
                    "device_fault",
                    code=msg.code.name,
                    channel=msg.channel,
                    value=msg.value,
                )
            if msg.code is not FaultCode.COMMAND_WHILE_DISARMED:
                raise _Stop(StopReason.DEVICE_FAULT, _fault_detail(session, msg))
    return sample_frame


def _fault_detail(session: RigSession, report: FaultReport) -> str:
    """``"device reported SOFT_LIMIT: alpha = 0.264 rad outside ±0.262 rad (soft limit 0)"``."""
    text = f"device reported {report.code.name}"
    if report.code is FaultCode.SOFT_LIMIT and session.hello is not None:
        limit = soft_limit_of_fault(session.hello.rig, report.channel)
        if limit is not None:
            return (
                f"{text}: {describe_soft_limit(limit, report.value)} (soft limit {report.channel})"
            )
    if math.isfinite(report.value):
        return f"{text} (channel {report.channel}, value {report.value:g})"
    return text


def late_sample_wait_s(
    now_ns: int,
    *,
    next_deadline_ns: int,
    work_peak_ns: int,
    margin_ns: int,
    late_wait_s: float,
) -> float:
    """How long a tick that found no sample may wait for a late one [s] (<= 0: not at all).

    Up to ``late_wait_s``, and only while the tick's work (``work_peak_ns``, its recent peak)
    plus ``margin_ns`` still ends before ``next_deadline_ns``: a sample arriving later is left
    for the next tick instead of making this one overrun.

    Examples
    --------
    >>> late_sample_wait_s(0, next_deadline_ns=1_000_000, work_peak_ns=400_000,
    ...                    margin_ns=50_000, late_wait_s=3e-4)
    0.0003
    >>> round(late_sample_wait_s(0, next_deadline_ns=1_000_000, work_peak_ns=800_000,
    ...                          margin_ns=50_000, late_wait_s=3e-4), 6)
    0.00015
    """
    return min(late_wait_s, (next_deadline_ns - work_peak_ns - margin_ns - now_ns) * 1e-9)


def decayed_peak_ns(peak_ns: int, value_ns: int) -> int:
    """A running peak that forgets by 1/256 per update: ``max(value, peak − peak/256)``.

    After a spike the estimate halves in about 177 updates (0.35 s at 500 Hz), so one slow
    tick shortens the waits for late samples for a while, not forever.

    Examples
    --------
    >>> decayed_peak_ns(0, 500), decayed_peak_ns(1024, 500), decayed_peak_ns(1024, 2000)
    (500, 1020, 2000)
    """
    return max(value_ns, peak_ns - (peak_ns >> 8))


def _safe_stop(session: RigSession, n_u: int) -> None:
    """Zero command and disarm; a dead link is logged, not raised."""
    try:
        session.command([0.0] * n_u, reply_to_seq=0)
        session.disarm()
    except RigLinkError as exc:
        _log.warning("could not send the safe stop (%s); the device watchdog will zero it", exc)
