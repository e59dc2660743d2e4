"""A rig emulator: the nonlinear simulator behind a serial link, in real time, as firmware.

:class:`RigEmulator` runs :class:`plants.RigSimulation` against the wall clock. Every
``1/rate_hz`` seconds it samples the sensor models and sends a
:class:`hw_io.messages.SensorSample`; between samples it waits on the link and applies each
valid :class:`hw_io.messages.ActuatorCommand` the moment it arrives (zero-order hold, quantised
to the physics step). Safety is the firmware's (:class:`hw_io.device_safety.DeviceSafety`):
command watchdog, host heartbeat supervision (each host heartbeat is answered), soft limits ⇒
e-stop, commands refused while disarmed. Faults can be injected
(:class:`FaultInjection`) and everything the "hardware" did is written to a device-side run log
(:mod:`hw_io.runlog` format) with one row per event: ``t`` (device clock [s]), ``aux.event``
(:class:`AppliedEvent`), ``aux.seq`` (sequence number of the sample sent or of the command
received), ``aux.flags`` (:class:`hw_io.messages.DeviceFlags` after the event), ``u.<input>``
(actuator value applied from this instant), ``x.<state>`` (true state), ``y.<output>``
(measurement sent; NaN on rows that are not samples).

Between runs (:attr:`EmulatorConfig.hold_after_disarm`, the default) a ``Disarm`` puts the rig
back at its start state and holds it there until the next arm, as an operator who lifts the
fallen pendulum back up would: every run against one emulator starts as the first did (event
``held`` in the device log). Without it the rig behaves as a real one left alone: the pendulum
falls and hangs down, and the device refuses the next arm with ``SOFT_LIMIT``.

:class:`EmulatorProcess` runs an emulator in its own process behind a fresh pseudo-terminal and
stops it cleanly.
"""

from __future__ import annotations

import enum
import logging
import math
import multiprocessing as mp
import os
import signal
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from hw_io.device_safety import DeviceSafety
from hw_io.errors import EmulatorError, LinkClosed
from hw_io.heartbeat import (
    HOST_HEARTBEAT_INTERVAL_S,
    HOST_LOST_TIMEOUT_S,
    heartbeat_announcement_problem,
)
from hw_io.messages import (
    SCHEMA_HASH,
    ActuatorCommand,
    Arm,
    ChannelInfo,
    Disarm,
    EStop,
    FaultCode,
    FaultReport,
    Heartbeat,
    Hello,
    HelloRequest,
    Message,
    SensorSample,
    TimeSyncReply,
    TimeSyncRequest,
)
from hw_io.protocol import PROTOCOL_VERSION, StreamDecoder, encode_frame
from hw_io.realtime import RealtimeSettings, realtime_context
from hw_io.runlog import Column, RunLogWriter
from hw_io.soft_limits import soft_limits_of
from hw_io.transport import ByteChannel

_log = logging.getLogger(__name__)


class AppliedEvent(enum.IntEnum):
    """Value of the ``aux.event`` column of the device-side log."""

    SAMPLE = 0
    COMMAND = 1
    SAFETY_ZERO = 2
    ARM = 3
    DISARM = 4
    REFUSED = 5
    HOST_HEARTBEAT = 6


#: Largest injected send delay [s]: the frames in flight (latency × rate) are held in memory,
#: and a host gives up long before (handshake 2 s, silence tens of ms by default).
MAX_LATENCY_S = 1.0


@dataclass(frozen=True)
class FaultInjection:
    """Faults the emulator injects, for tests of the host's robustness.

    Attributes
    ----------
    corrupt_rate : float
        Probability that each byte, in either direction, is replaced by a random other byte.
    drop_rate : float
        Probability that a frame, in either direction, is lost.
    latency_s : float
        Extra delay of every frame the device sends [s].
    stall_at_s, stall_s : float
        Time after the first arm [s] at which the firmware freezes, and for how long [s] (no
        samples sent, no input processed; physics goes on with the actuator held). ``nan`` for
        none.
    disconnect_at_s : float
        Time after the first arm [s] at which the link is cut for good (``nan`` for never); the
        device then runs on with its watchdog until stopped.
    wedge_at_s, wedge_s : float
        Time after the first arm [s] at which the firmware's main loop wedges, and for how long
        [s], while its sampling interrupt goes on: samples keep streaming (with the flags of the
        moment it wedged) but nothing received is handled, no heartbeat is answered and no safety
        check runs. Only the host's heartbeat check can see it. ``nan`` for none.

    Fault times count from the first arm, so a test can place them in the host's run.
    """

    corrupt_rate: float = 0.0
    drop_rate: float = 0.0
    latency_s: float = 0.0
    stall_at_s: float = math.nan
    stall_s: float = 0.0
    disconnect_at_s: float = math.nan
    wedge_at_s: float = math.nan
    wedge_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("corrupt_rate", "drop_rate"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name} must be in [0, 1); got {value!r}")
        for name in ("latency_s", "stall_s", "wedge_s"):
            value = getattr(self, name)
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0; got {value!r}")
        if not self.latency_s <= MAX_LATENCY_S:
            raise ValueError(
                f"latency_s must be finite and <= {MAX_LATENCY_S:g} s (every frame is held that "
                f"long: the host's handshake would time out first); got {self.latency_s!r}"
            )


@dataclass(frozen=True)
class EmulatorConfig:
    """What to emulate and how.

    Attributes
    ----------
    rig : str
        ``"pendulum"``, ``"macha"`` or ``"tora"`` (:func:`plants.get_rig`).
    rate_hz : float
        Sensor sample rate [Hz].
    watchdog_periods : float
        Watchdog timeout in sample periods (no valid command for longer ⇒ actuators zero).
    physics_dt_s : float or None
        Physics step [s]; default ``min(period / 2, 5e-4)``.
    x0 : tuple of float or None
        Initial state (SI); default the rig's ``default_x0``.
    hold_until_armed : bool
        Keep the rig at ``x0`` until the first arm (an operator holding the pendulum up).
    hold_after_disarm : bool
        On a ``Disarm``, put the rig back at ``x0`` (at rest, sensor lags and stiction
        reset) and hold it there until the next arm, as an operator who catches the pendulum
        and holds it up for the next run: every run against one emulator starts as the first
        did. ``False``: after a disarm the rig moves on freely with zero actuation, as a real
        one does (the pendulum falls and hangs down), and the next arm is refused with
        ``SOFT_LIMIT`` until the emulator is restarted. A fault that zeroes the actuators
        without a ``Disarm`` (watchdog, soft limit, host lost) does not re-hold the rig; the
        host's safe stop sends the ``Disarm`` after it.
    seed : int or None
        Seed of the sensor noise and of the fault injection.
    sensors : bool
        Apply the sensor models (noise, quantisation) of :class:`plants.RigSimulation`.
    applied_log : str or None
        Path of the device-side log (columns in the module docstring).
    faults : FaultInjection
        Injected faults.
    rig_options : dict
        Keyword arguments of :func:`plants.get_rig`.
    fifo_priority : int or None
        ``SCHED_FIFO`` priority of the emulator loop when permitted (firmware does not get
        preempted by the host's other work); ``None`` for the normal scheduler.
    heartbeat_interval_s : float
        Host heartbeat period [s] the device announces in its Hello (it expects one at least
        this often).
    host_lost_timeout_s : float
        No host heartbeat for longer than this [s] ⇒ host lost; announced in the Hello. At
        least two heartbeat intervals.
    cpus : frozenset of int or None
        CPUs to pin the emulator process to (e.g. away from the runner's, so neither preempts
        the other on a small machine); ``None`` leaves the affinity alone.
    disturbance_amplitude : float
        Amplitude of a harmonic external disturbance ``d = A sin(ω (t − t_arm))`` on the rig's
        disturbance input (the TORA exosystem force F_d = w₁ with ``w(0) = (0, A)``) [N], from
        the first arm — as the H-bridge's low-level loop produces it on the real TORA. 0: none.
    disturbance_omega_rad_s : float
        Its angular frequency ω [rad/s] (the TORA paper: 2π).
    """

    rig: str
    rate_hz: float = 500.0
    watchdog_periods: float = 3.0
    physics_dt_s: float | None = None
    x0: tuple[float, ...] | None = None
    hold_until_armed: bool = True
    hold_after_disarm: bool = True
    seed: int | None = None
    sensors: bool = True
    applied_log: str | None = None
    faults: FaultInjection = field(default_factory=FaultInjection)
    rig_options: dict[str, Any] = field(default_factory=dict)
    fifo_priority: int | None = 60
    heartbeat_interval_s: float = HOST_HEARTBEAT_INTERVAL_S
    host_lost_timeout_s: float = HOST_LOST_TIMEOUT_S
    cpus: frozenset[int] | None = None
    disturbance_amplitude: float = 0.0
    disturbance_omega_rad_s: float = 2.0 * math.pi

    def __post_init__(self) -> None:
        if not isinstance(self.faults, FaultInjection):
            raise TypeError(
                "faults: expected a hw_io.FaultInjection; got "
                f"{self.faults!r} ({type(self.faults).__name__})"
            )
        for name in ("hold_until_armed", "hold_after_disarm", "sensors"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name}: expected a bool; got {getattr(self, name)!r}")
        if self.seed is not None and not (
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0
        ):
            raise ValueError(f"seed must be None or an int >= 0; got {self.seed!r}")
        if not (math.isfinite(self.disturbance_amplitude) and self.disturbance_amplitude >= 0):
            raise ValueError(
                f"disturbance_amplitude must be finite and >= 0; got {self.disturbance_amplitude!r}"
            )
        if not (math.isfinite(self.disturbance_omega_rad_s) and self.disturbance_omega_rad_s > 0):
            raise ValueError(
                f"disturbance_omega_rad_s must be finite and > 0; got {self.disturbance_omega_rad_s!r}"
            )
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 20_000.0):
            raise ValueError(f"rate_hz must be in [1, 20000] Hz; got {self.rate_hz!r}")
        problem = heartbeat_announcement_problem(
            self.heartbeat_interval_s, self.host_lost_timeout_s
        )
        if problem is not None:
            raise ValueError(problem)
        if not self.watchdog_periods >= 1.0:
            raise ValueError(f"watchdog_periods must be >= 1; got {self.watchdog_periods!r}")
        if self.physics_dt_s is not None and not 0 < self.physics_dt_s <= 1.0 / self.rate_hz:
            raise ValueError(
                f"physics_dt_s must be in (0, 1/rate_hz = {1.0 / self.rate_hz:g}] s; "
                f"got {self.physics_dt_s!r}"
            )

    @property
    def period_s(self) -> float:
        """Sample period [s]."""
        return 1.0 / self.rate_hz

    @property
    def watchdog_timeout_s(self) -> float:
        """Watchdog timeout [s]."""
        return self.watchdog_periods / self.rate_hz


@dataclass(frozen=True)
class EmulatorReport:
    """What an emulator run did.

    Attributes
    ----------
    samples_sent, commands_applied, commands_refused : int
        Counts over the run.
    faults : tuple of str
        Fault codes raised, in order.
    overruns : int
        Sample instants the emulator missed (it was late by more than a period).
    dropped_writes : int
        Frames lost because nobody read the link.
    rx_crc_errors, rx_resyncs : int
        Receive-side decoder statistics.
    duration_s : float
        Device time at the end [s].
    """

    samples_sent: int
    commands_applied: int
    commands_refused: int
    faults: tuple[str, ...]
    overruns: int
    dropped_writes: int
    rx_crc_errors: int
    rx_resyncs: int
    duration_s: float


class RigEmulator:
    """Serve one simulated rig on a byte channel in real time.

    Parameters
    ----------
    config : EmulatorConfig
        What to emulate.
    channel : ByteChannel
        The device end of the link (:class:`hw_io.pseudo_terminal.PtyEndpoint` or a
        :class:`hw_io.transport.SerialLink`).
    """

    def __init__(self, config: EmulatorConfig, channel: ByteChannel) -> None:
        import plants  # the emulator is the only part of hw_io that needs the rig models

        self.config = config
        self.channel: ByteChannel | None = channel
        self.plant = plants.get_rig(config.rig, **config.rig_options)
        period = config.period_s
        self.physics_dt_s = config.physics_dt_s or min(period / 2.0, 5e-4)
        self.sim = self._new_simulation()
        lo, hi = self.plant.input_limits
        self.safety = DeviceSafety(
            np.asarray(lo, dtype=float),
            np.asarray(hi, dtype=float),
            watchdog_timeout_s=config.watchdog_timeout_s,
            soft_limits=soft_limits_of(self.plant),
            host_lost_timeout_s=config.host_lost_timeout_s,
        )
        self.hello = Hello(
            protocol_version=PROTOCOL_VERSION,
            schema_hash=SCHEMA_HASH,
            rig=config.rig,
            sample_rate_hz=config.rate_hz,
            watchdog_timeout_s=config.watchdog_timeout_s,
            heartbeat_interval_s=config.heartbeat_interval_s,
            host_lost_timeout_s=config.host_lost_timeout_s,
            sensors=tuple(
                ChannelInfo(n, u)
                for n, u in zip(self.plant.output_names, self.plant.output_units, strict=True)
            ),
            actuators=tuple(
                ChannelInfo(n, u, float(a), float(b))
                for n, u, a, b in zip(
                    self.plant.input_names, self.plant.input_units, lo, hi, strict=True
                )
            ),
        )
        self._rng = np.random.default_rng(None if config.seed is None else config.seed + 1)
        self._decoder = StreamDecoder()
        self._tx_seq = 0
        self._outbox: deque[tuple[float, bytes]] = deque()
        self._t0_ns = 0
        self._held = config.hold_until_armed
        self._disturbance: Any = None
        if config.disturbance_amplitude > 0:
            if self.plant.n_disturbances == 0:
                raise ValueError(
                    f"rig {config.rig!r} has no disturbance input for disturbance_amplitude"
                )
            if not config.hold_until_armed:
                self._disturbance = self._harmonic_disturbance(0.0)
        self._first_arm_s = math.inf
        self._physics_t = 0.0
        self._counts = {"samples": 0, "applied": 0, "refused": 0, "overruns": 0}
        self._faults: list[str] = []
        self._log: RunLogWriter | None = None
        self._row = np.empty(0)

    # ------------------------------------------------------------------ clock and physics
    def _new_simulation(self) -> Any:
        """The rig at ``x0`` (or its ``default_x0``), at rest, with fresh sensor models."""
        import plants

        config = self.config
        return plants.RigSimulation(
            self.plant,
            x0=None if config.x0 is None else np.asarray(config.x0, dtype=float),
            dt=self.physics_dt_s,
            seed=config.seed,
            sensors="default" if config.sensors else None,
        )

    def _hold_at_start(self, t: float) -> None:
        """Put the rig back at its start state and hold it there until the next arm."""
        self._advance_to(t)  # the physics up to the disarm, as it happened
        self.sim = self._new_simulation()
        self._held = True
        self._event(t, "held", x=[float(v) for v in self.sim.x])

    def now_s(self) -> float:
        """Device clock [s] since :meth:`run` started."""
        return (time.monotonic_ns() - self._t0_ns) * 1e-9

    def _harmonic_disturbance(self, t_start: float) -> Any:
        """``d(t, x) = A sin(ω (t − t_start))`` on every disturbance input of the rig."""
        amplitude = self.config.disturbance_amplitude
        omega = self.config.disturbance_omega_rad_s
        n = self.plant.n_disturbances

        def disturbance(t: float, x: Any) -> list[float]:
            return [amplitude * math.sin(omega * (t - t_start))] * n

        return disturbance

    def _advance_to(self, t: float) -> None:
        """Integrate the physics up to device time ``t`` with the actuator held (whole steps)."""
        n_steps = math.floor((t - self._physics_t) / self.physics_dt_s + 1e-9)
        if n_steps <= 0:
            return
        duration = n_steps * self.physics_dt_s
        if not self._held:  # held: the operator keeps the rig at x0 until the first arm
            self.sim.advance(self.safety.u, duration, self._disturbance)
        self._physics_t += duration

    # ------------------------------------------------------------------ transmit
    def _send(self, message: Message, t: float) -> None:
        frame = encode_frame(message, seq=self._tx_seq, timestamp_us=round(t * 1e6))
        self._tx_seq = (self._tx_seq + 1) & 0xFFFF
        faults = self.config.faults
        if faults.drop_rate and self._rng.random() < faults.drop_rate:
            return
        frame = self._corrupt(frame)
        self._outbox.append((t + faults.latency_s, frame))
        self._flush_outbox(t)

    def _flush_outbox(self, t: float) -> None:
        while self._outbox and self._outbox[0][0] <= t + 1e-6:
            _, frame = self._outbox.popleft()
            if self.channel is not None:
                try:
                    self.channel.write(frame)
                except LinkClosed:
                    _log.warning("emulator link closed by the host side")
                    self._disconnect()

    def _corrupt(self, data: bytes) -> bytes:
        rate = self.config.faults.corrupt_rate
        if not rate:
            return data
        buf = np.frombuffer(data, dtype=np.uint8).copy()
        hit = self._rng.random(buf.size) < rate
        if hit.any():
            buf[hit] ^= self._rng.integers(1, 256, size=int(hit.sum()), dtype=np.uint8)
        return buf.tobytes()

    def _disconnect(self) -> None:
        if self.channel is not None:
            self.channel.close()
            self.channel = None
            self._event(self.now_s(), "disconnect")

    # ------------------------------------------------------------------ log
    def _open_log(self) -> None:
        if self.config.applied_log is None:
            return
        p = self.plant
        columns = [
            Column("t", "t", "s"),
            Column("event", "aux"),
            Column("seq", "aux"),
            Column("flags", "aux"),
            *(Column(n, "u", u) for n, u in zip(p.input_names, p.input_units, strict=True)),
            *(Column(n, "x", u) for n, u in zip(p.state_names, p.state_units, strict=True)),
            *(Column(n, "y", u) for n, u in zip(p.output_names, p.output_units, strict=True)),
        ]
        self._log = RunLogWriter(
            self.config.applied_log,
            columns,
            config=_config_dict(self.config),
            handshake=asdict(self.hello),
            meta={"side": "device", "rig": self.config.rig, "physics_dt_s": self.physics_dt_s},
            chunk_rows=512,
            flush_interval_s=0.1,
        )
        self._row = np.full(len(columns), math.nan)

    def _record(self, t: float, event: AppliedEvent, seq: int, y: np.ndarray | None = None) -> None:
        if self._log is None:
            return
        n_u, n_x = self.safety.u.size, self.plant.n_states
        row = self._row
        row[:4] = (t, int(event), seq, int(self.safety.flags))
        row[4 : 4 + n_u] = self.safety.u
        row[4 + n_u : 4 + n_u + n_x] = self.sim.x
        row[4 + n_u + n_x :] = math.nan if y is None else y
        self._log.append(row)

    def _event(self, t: float, kind: str, **detail: Any) -> None:
        if self._log is not None:
            self._log.event(t, kind, **detail)

    def _fault(self, t: float, report: FaultReport | None) -> None:
        if report is None:
            return
        self._send(report, t)
        if report.code is FaultCode.HOST_LOST and self.safety.latched is not FaultCode.HOST_LOST:
            # Disarmed (or an Arm refused): nothing was made safe; an event, not a fault.
            self._event(t, "host_lost", heartbeat_age_s=report.value, flags=int(report.flags))
        elif report.code is not FaultCode.COMMAND_WHILE_DISARMED:
            self._faults.append(report.code.name)
            self._record(t, AppliedEvent.SAFETY_ZERO, 0)
            self._event(
                t, "fault", code=report.code.name, channel=report.channel, value=report.value
            )

    # ------------------------------------------------------------------ receive
    def _handle(self, t: float, seq: int, message: Message) -> None:
        if isinstance(message, ActuatorCommand):
            report = self.safety.on_command(t, message.values)
            if report is None:
                self._counts["applied"] += 1
                self._record(t, AppliedEvent.COMMAND, seq)
            else:
                self._counts["refused"] += 1
                self._record(t, AppliedEvent.REFUSED, seq)
                if self._counts["refused"] <= 3 or self._counts["refused"] % 100 == 0:
                    self._fault(t, report)
        elif isinstance(message, HelloRequest):
            self._send(self.hello, t)
        elif isinstance(message, Arm):
            if self._held and self.config.disturbance_amplitude > 0:
                self._disturbance = self._harmonic_disturbance(self.sim.t)
            self._held = False
            self._first_arm_s = min(self._first_arm_s, t)
            self._fault(t, self.safety.on_arm(t, self.sim.x))
            self._record(t, AppliedEvent.ARM, seq)
            self._event(t, "arm", armed=self.safety.armed)
        elif isinstance(message, Disarm):
            self.safety.on_disarm()
            self._record(t, AppliedEvent.DISARM, seq)
            self._event(t, "disarm")
            if self.config.hold_after_disarm:
                self._hold_at_start(t)
        elif isinstance(message, EStop):
            self._fault(t, self.safety.on_estop())
        elif isinstance(message, TimeSyncRequest):
            self._send(TimeSyncReply(message.host_time_us, round(t * 1e6)), t)
        elif isinstance(message, Heartbeat):
            self.safety.on_heartbeat(t)
            self._record(t, AppliedEvent.HOST_HEARTBEAT, seq)
            self._send(Heartbeat(self.safety.flags), t)

    def _receive(self) -> None:
        if self.channel is None:
            return
        try:
            data = self.channel.read_available()
        except LinkClosed:
            self._disconnect()
            return
        if not data:
            return
        frames = self._decoder.feed(self._corrupt(data))
        t = self.now_s()
        self._advance_to(t)
        drop = self.config.faults.drop_rate
        for frame in frames:
            if drop and self._rng.random() < drop:
                continue
            self._handle(t, frame.seq, frame.message)

    # ------------------------------------------------------------------ main loop
    def _sample(self, t: float, *, checks: bool = True) -> None:
        self._advance_to(t)
        if checks:
            self._fault(t, self.safety.check(t, self.sim.x))
        y = np.asarray(self.sim.measure(), dtype=float)
        seq = self._tx_seq
        self._send(SensorSample(self.safety.flags, tuple(y.tolist())), t)
        self._counts["samples"] += 1
        self._record(t, AppliedEvent.SAMPLE, seq, y)

    def run(self, *, stop: Any = None, duration_s: float = math.inf) -> EmulatorReport:
        """Serve the rig until ``stop`` (an object with ``is_set()``) is set or ``duration_s``.

        Returns
        -------
        EmulatorReport
            Counts of the run.

        Raises
        ------
        ValueError
            If ``duration_s`` is not > 0 (``inf`` is: until ``stop``).
        """
        if not (isinstance(duration_s, int | float) and duration_s > 0):
            raise ValueError(f"duration_s must be > 0 [s] (inf: until stopped); got {duration_s!r}")
        cfg = self.config
        self._open_log()
        if self.channel is not None:
            self.channel.write(b"\x00")
        self._event(0.0, "start", rate_hz=cfg.rate_hz)
        # No mlockall: the emulator stands in for firmware, and locking would make every
        # emulator process of a test session resident at its full mapped size.
        settings = RealtimeSettings(
            fifo_priority=cfg.fifo_priority,
            cpus=cfg.cpus,
            spin_s=0.0,
            freeze_gc=True,
            lock_memory=False,
        )
        try:
            with realtime_context(settings):
                self._t0_ns = time.monotonic_ns()
                next_tick = 0.0
                while not (stop is not None and stop.is_set()) and self.now_s() < duration_s:
                    next_tick = self._iterate(next_tick)
        finally:
            t = self.now_s()
            self.safety.on_disarm()
            self._record(t, AppliedEvent.DISARM, 0)
            report = self._report(t)
            if self._log is not None:
                self._log.close(asdict(report))
        return report

    def _iterate(self, next_tick: float) -> float:
        """One pass of the firmware loop; returns the next sample instant [s].

        Waits for whichever comes first — host bytes, the next sample instant, the watchdog's
        deadline, a delayed frame's release — and handles it.
        """
        period = self.config.period_s
        faults = self.config.faults
        t = self.now_s()
        since_arm = t - self._first_arm_s
        if faults.stall_at_s <= since_arm < faults.stall_at_s + faults.stall_s:
            time.sleep(min(0.01, faults.stall_at_s + faults.stall_s - since_arm))
            return next_tick
        if since_arm >= faults.disconnect_at_s and self.channel is not None:
            self._disconnect()
        if faults.wedge_at_s <= since_arm < faults.wedge_at_s + faults.wedge_s:
            return self._wedged(t, next_tick)
        safety_s = self.safety.next_deadline()
        wake = min(next_tick, safety_s + 1e-5)
        if self._outbox:
            wake = min(wake, self._outbox[0][0])
        if wake > t:
            if self.channel is None:
                time.sleep(wake - t)
            elif self.channel.wait_readable(wake - t):
                self._receive()
                return next_tick
            t = self.now_s()
        self._flush_outbox(t)
        if t > safety_s:
            # The watchdog (and the host-heartbeat check) trips at its own deadline, not at the
            # next sample instant; what the host sent before it must land first (on a pty a
            # kernel worker that a loaded machine runs late delivers it: a trip for bytes stuck
            # there would be the pty's fault, not the host's).
            settle = getattr(self.channel, "settle_input", None)
            if settle is not None:
                settle()
            self._receive()
            self._advance_to(t)
            self._fault(t, self.safety.check(t, self.sim.x))
        if t < next_tick:
            return next_tick
        self._receive()
        self._sample(t)  # stamped with the instant the state was really sampled
        next_tick += period
        if t > next_tick:  # late by more than a period: skip, never catch up
            missed = math.floor((t - next_tick) / period) + 1
            self._counts["overruns"] += missed
            next_tick += missed * period
        return next_tick

    def _wedged(self, t: float, next_tick: float) -> float:
        """The main loop is stuck; the sampling interrupt still streams samples."""
        if t < next_tick:
            time.sleep(min(next_tick - t, 0.01))
            return next_tick
        self._sample(t, checks=False)
        return next_tick + self.config.period_s * (
            math.floor((t - next_tick) / self.config.period_s) + 1
        )

    def _report(self, t: float) -> EmulatorReport:
        stats = self._decoder.stats
        dropped = getattr(self.channel, "dropped_writes", 0) if self.channel is not None else 0
        return EmulatorReport(
            samples_sent=self._counts["samples"],
            commands_applied=self._counts["applied"],
            commands_refused=self._counts["refused"],
            faults=tuple(self._faults),
            overruns=self._counts["overruns"],
            dropped_writes=int(dropped),
            rx_crc_errors=stats.crc_errors,
            rx_resyncs=stats.resyncs,
            duration_s=t,
        )


def _config_dict(config: EmulatorConfig) -> dict[str, Any]:
    d = asdict(config)
    d["faults"] = asdict(config.faults)
    return d


def _process_main(config: EmulatorConfig, conn: Any, stop: Any) -> None:
    """Entry point of :class:`EmulatorProcess`'s child."""
    from hw_io.pseudo_terminal import PtyEndpoint

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        endpoint = PtyEndpoint()
        emulator = RigEmulator(config, endpoint)
    except Exception as exc:  # reported to the parent, which raises EmulatorError
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        conn.close()
        return
    conn.send(("ready", endpoint.slave_path))
    try:
        report = emulator.run(stop=stop)
        conn.send(("done", report))
    finally:
        endpoint.close()
        conn.close()


class EmulatorProcess:
    """A :class:`RigEmulator` in its own process behind a new pseudo-terminal.

    Parameters
    ----------
    config : EmulatorConfig
        What to emulate.
    start_timeout_s : float
        How long :meth:`start` waits for the child to report its pty [s].
    start_method : str
        :mod:`multiprocessing` start method. The default ``"forkserver"`` imports the rig models
        once in a server process and forks each emulator from it (fast restarts, no inherited
        threads); ``"spawn"`` starts from scratch every time.

    Examples
    --------
    ::

        with EmulatorProcess(EmulatorConfig("pendulum")) as emu:
            with SerialLink(emu.port) as link:
                ...
        print(emu.report)
    """

    def __init__(
        self,
        config: EmulatorConfig,
        *,
        start_timeout_s: float = 30.0,
        start_method: str = "forkserver",
    ) -> None:
        self.config = config
        self.start_timeout_s = start_timeout_s
        self.port: str | None = None
        self.report: EmulatorReport | None = None
        ctx: Any = mp.get_context(start_method)
        if start_method == "forkserver":
            ctx.set_forkserver_preload(["plants", "hw_io.emulator", "hw_io.pseudo_terminal"])
        self._stop = ctx.Event()
        self._parent, child = ctx.Pipe()
        self._process = ctx.Process(
            target=_process_main,
            args=(config, child, self._stop),
            name=f"emulator-{config.rig}",
            daemon=True,
        )
        self._child_conn = child

    @property
    def pid(self) -> int | None:
        """Process id of the child once started."""
        return self._process.pid

    def start(self) -> str:
        """Start the child and return the pty path the host should open.

        Raises
        ------
        EmulatorError
            If the child fails to start or does not report within ``start_timeout_s``.
        """
        self._process.start()
        self._child_conn.close()
        if not self._parent.poll(self.start_timeout_s):
            self._kill()
            raise EmulatorError(self.config.rig, f"did not start within {self.start_timeout_s} s")
        try:
            kind, value = self._parent.recv()
        except EOFError:
            self._process.join(5.0)
            raise EmulatorError(
                self.config.rig, f"child exited with code {self._process.exitcode} before starting"
            ) from None
        if kind != "ready":
            self._process.join(5.0)
            raise EmulatorError(self.config.rig, str(value))
        self.port = str(value)
        _log.info("emulator %s (pid %s) serving on %s", self.config.rig, self.pid, self.port)
        return self.port

    def stop(self, timeout_s: float = 5.0) -> EmulatorReport | None:
        """Ask the child to stop, wait up to ``timeout_s`` [s], kill it if it does not."""
        self._stop.set()
        if self._parent.poll(timeout_s):
            try:
                kind, value = self._parent.recv()
                if kind == "done":
                    self.report = value
            except EOFError:
                pass
        self._process.join(timeout_s)
        if self._process.is_alive():
            _log.warning("emulator did not stop within %g s; killing it", timeout_s)
            self._kill()
        return self.report

    def _kill(self) -> None:
        if self._process.is_alive():
            os.kill(self._process.pid, signal.SIGKILL)  # type: ignore[arg-type]
            self._process.join(5.0)

    def __enter__(self) -> EmulatorProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
