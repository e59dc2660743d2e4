"""The host side of the rig protocol over one link: handshake, arm, commands, time sync.

:class:`RigSession` owns the sequence numbers and the :class:`hw_io.protocol.StreamDecoder` of a
link and offers the few exchanges the runner and the benchmarks need. It does no timing of its
own beyond the explicit timeouts of the waiting calls, and the host heartbeat: from a successful
handshake on, every :meth:`RigSession.poll` (and so every wait) sends a
:class:`hw_io.messages.Heartbeat` when one is due (:mod:`hw_io.heartbeat`) and counts the device's
answers, so a host that polls at least as often as the interval the device announced in its
:class:`hw_io.messages.Hello` heartbeats at that rate, armed or not.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hw_io.command_frame import CommandFrameEncoder
from hw_io.errors import DeviceFault, HandshakeMismatch, LinkTimeout
from hw_io.heartbeat import (
    HOST_HEARTBEAT_INTERVAL_S,
    HeartbeatSchedule,
    heartbeat_announcement_problem,
)
from hw_io.messages import (
    SCHEMA_HASH,
    Arm,
    DeviceFlags,
    Disarm,
    EStop,
    EStopReason,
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
from hw_io.protocol import PROTOCOL_VERSION, DecoderStats, Frame, StreamDecoder, encode_frame
from hw_io.soft_limits import ARM_REFUSED_SOFT_LIMIT_HINT, soft_limit_of_fault
from hw_io.transport import ByteChannel

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimeSyncResult:
    """One time-sync exchange (Cristian's algorithm).

    Attributes
    ----------
    round_trip_s : float
        Host send → host receive of the reply [s].
    offset_s : float
        Device clock minus host clock at the midpoint of the exchange [s].
    """

    round_trip_s: float
    offset_s: float


class RigSession:
    """Protocol session of the host with one rig.

    Parameters
    ----------
    link : ByteChannel
        An open transport (:class:`hw_io.transport.SerialLink`).
    clock_ns : callable
        Monotonic clock [ns] used for frame timestamps and timeouts.
    heartbeat_interval_s : float or None
        Longest host heartbeat period [s] after the handshake; the device's announced
        interval (:attr:`hw_io.messages.Hello.heartbeat_interval_s`) is used when shorter.
        ``None``: no heartbeats (the device then refuses to arm).

    Attributes
    ----------
    hello : Hello or None
        The device's handshake once :meth:`handshake` succeeded.
    heartbeats : HeartbeatSchedule
        Heartbeats sent and answered.
    """

    def __init__(
        self,
        link: ByteChannel,
        *,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        heartbeat_interval_s: float | None = HOST_HEARTBEAT_INTERVAL_S,
    ) -> None:
        self.link = link
        self.hello: Hello | None = None
        self.heartbeats = HeartbeatSchedule(heartbeat_interval_s)
        self._clock_ns = clock_ns
        self._t0_ns = clock_ns()
        self._seq = 0
        self._decoder = StreamDecoder()
        self._pending: list[Frame] = []
        self._command_frames: CommandFrameEncoder | None = None  # made for the first command
        # Start with a delimiter so whatever partial bytes the device holds end there.
        self.link.write(b"\x00")

    @property
    def stats(self) -> DecoderStats:
        """Decoder statistics of the received stream."""
        return self._decoder.stats

    def now_us(self) -> int:
        """Host clock since the session started [µs]."""
        return (self._clock_ns() - self._t0_ns) // 1000

    def send(self, message: Message) -> None:
        """Frame and send ``message`` with the next sequence number and the host timestamp."""
        self.link.write(encode_frame(message, seq=self._seq, timestamp_us=self.now_us()))
        self._seq = (self._seq + 1) & 0xFFFF

    def poll(self) -> list[Frame]:
        """Return the frames received since the last call (non-blocking); heartbeat if due.

        Frames that arrived behind the one a :meth:`wait_for` returned come first. Device
        heartbeats among them count as answers (:attr:`heartbeats`).
        """
        data = self.link.read_available()
        if data:
            frames = self._decoder.feed(data)
            for frame in frames:
                if type(frame.message) is Heartbeat:
                    self.heartbeats.on_answer()
        else:
            frames = []
        if self._pending:
            frames = self._pending + frames
            self._pending = []
        if self.heartbeats.due(now_ns := self._clock_ns()):
            self._heartbeat(now_ns)
        return frames

    def _heartbeat(self, now_ns: int) -> None:
        self.send(Heartbeat())
        self.heartbeats.on_sent(now_ns)

    def heartbeat(self) -> None:
        """Send a heartbeat now (the schedule continues from it)."""
        self._heartbeat(self._clock_ns())

    def stop_heartbeats(self) -> None:
        """Send no more heartbeats: the device will declare the host lost."""
        self.heartbeats.stop()

    def unanswered_heartbeat_s(self) -> float:
        """How long the oldest unanswered host heartbeat has waited [s] (0 if none)."""
        return self.heartbeats.unanswered_s(self._clock_ns())

    def wait_for(self, accept: Callable[[Frame], bool], *, timeout_s: float, what: str) -> Frame:
        """Poll until a frame satisfies ``accept`` and return it.

        ``accept`` sees every frame in order (it may raise to abort the wait, e.g. on a fault
        report); frames before the accepted one are consumed, frames after it are returned by
        the next :meth:`poll`.

        Raises
        ------
        LinkTimeout
            If none arrives within ``timeout_s`` [s].
        """
        deadline = self._clock_ns() + int(timeout_s * 1e9)
        while True:
            frames = self.poll()
            for i, frame in enumerate(frames):
                if accept(frame):
                    self._pending = frames[i + 1 :]
                    return frame
            left_s = (deadline - self._clock_ns()) * 1e-9
            if left_s <= 0:
                raise LinkTimeout(what, timeout_s)
            self.link.wait_readable(min(left_s, 0.05))

    def handshake(
        self,
        *,
        timeout_s: float = 2.0,
        retry_s: float = 0.2,
        expected_rig: str | None = None,
        expected_sensors: Sequence[str] | None = None,
        expected_actuators: Sequence[str] | None = None,
    ) -> Hello:
        """Exchange :class:`HelloRequest` / :class:`Hello` and check the answer.

        Raises
        ------
        LinkTimeout
            No :class:`Hello` within ``timeout_s`` [s] (requests are repeated every ``retry_s``).
        HandshakeMismatch
            Different protocol version, schema hash, rig or channel names; or a host-lost
            timeout shorter than two announced heartbeat intervals.
        """
        deadline = self._clock_ns() + int(timeout_s * 1e9)
        hello: Hello | None = None
        while hello is None:
            self.send(HelloRequest(PROTOCOL_VERSION, SCHEMA_HASH))
            left_s = (deadline - self._clock_ns()) * 1e-9
            if left_s <= 0:
                raise LinkTimeout("Hello", timeout_s)
            try:
                frame = self.wait_for(
                    lambda f: isinstance(f.message, Hello),
                    timeout_s=min(retry_s, left_s),
                    what="Hello",
                )
            except LinkTimeout:
                continue
            hello = frame.message  # type: ignore[assignment]
        assert isinstance(hello, Hello)
        checks: list[tuple[str, object, object]] = [
            ("protocol_version", PROTOCOL_VERSION, hello.protocol_version),
            ("schema_hash", SCHEMA_HASH, hello.schema_hash),
        ]
        if expected_rig is not None:
            checks.append(("rig", expected_rig, hello.rig))
        if expected_sensors is not None:
            checks.append(
                ("sensors", tuple(expected_sensors), tuple(c.name for c in hello.sensors))
            )
        if expected_actuators is not None:
            checks.append(
                ("actuators", tuple(expected_actuators), tuple(c.name for c in hello.actuators))
            )
        for field, expected, received in checks:
            if expected != received:
                raise HandshakeMismatch(field, expected, received)
        interval_s, lost_s = hello.heartbeat_interval_s, hello.host_lost_timeout_s
        problem = heartbeat_announcement_problem(interval_s, lost_s)
        if problem is not None:
            raise HandshakeMismatch(
                "heartbeat_interval_s, host_lost_timeout_s", problem, (interval_s, lost_s)
            )
        self.heartbeats.set_interval(interval_s)  # at least as often as the device asks
        self.hello = hello
        self._decoder.reset_sequence()
        self.heartbeats.start(self._clock_ns())  # the first is sent by the next poll
        _log.info(
            "handshake with %s: %d sensors, %d actuators at %g Hz; heartbeats every %g s "
            "(device loses the host after %g s)",
            hello.rig,
            len(hello.sensors),
            len(hello.actuators),
            hello.sample_rate_hz,
            interval_s,
            lost_s,
        )
        return hello

    def arm(self, *, timeout_s: float = 1.0) -> Frame:
        """Heartbeat, arm the device and wait for a sample that shows it armed without a fault.

        Heartbeats (re)start with this call unless the session was made without them.

        A ``HOST_LOST`` report while waiting may be about a gap before arming (the host was busy
        between handshake and arm; Arm clears it) or a refusal of this Arm; it only explains a
        failure: if no armed sample comes, :class:`DeviceFault` ``HOST_LOST`` is raised.

        Raises
        ------
        DeviceFault
            If the device refuses (e.g. a soft limit is violated, or it heard no heartbeat) or
            reports a fault meanwhile.
        LinkTimeout
            If no armed sample arrives within ``timeout_s`` [s] and no fault explains why.
        """
        if self.heartbeats.interval_ns is not None:  # (re)start heartbeating with this one
            self.heartbeats.start(self._clock_ns())
            self.heartbeat()
        self.send(Arm())
        host_lost: list[FaultReport] = []

        def armed(frame: Frame) -> bool:
            msg = frame.message
            if isinstance(msg, FaultReport) and msg.code is FaultCode.HOST_LOST:
                host_lost.append(msg)
            elif isinstance(msg, FaultReport) and msg.code is not FaultCode.COMMAND_WHILE_DISARMED:
                raise self._arm_fault(msg)
            return (
                isinstance(msg, SensorSample)
                and DeviceFlags.ARMED in msg.flags
                and DeviceFlags.FAULT_LATCHED not in msg.flags
            )

        try:
            return self.wait_for(armed, timeout_s=timeout_s, what="armed sensor sample")
        except LinkTimeout:
            if host_lost:
                last = host_lost[-1]
                raise DeviceFault(last.code.name, last.channel, last.value) from None
            raise

    def _arm_fault(self, report: FaultReport) -> DeviceFault:
        """The :class:`DeviceFault` of a fault reported while arming, told in the rig's words."""
        if report.code is not FaultCode.SOFT_LIMIT or self.hello is None:
            return DeviceFault(report.code.name, report.channel, report.value)
        return DeviceFault(
            report.code.name,
            report.channel,
            report.value,
            limit=soft_limit_of_fault(self.hello.rig, report.channel),
            hint=ARM_REFUSED_SOFT_LIMIT_HINT,
        )

    def command(self, values: Sequence[float], *, reply_to_seq: int) -> None:
        """Send an actuator command (values must be finite; see
        :class:`hw_io.messages.ActuatorCommand`).

        The frame is packed into a buffer kept for the actuator count
        (:class:`hw_io.command_frame.CommandFrameEncoder`): the same bytes as
        ``send(ActuatorCommand(...))``, without building the message.

        Raises
        ------
        ValueError
            If a value is not finite (nothing is sent).
        """
        encoder = self._command_frames
        if encoder is None or encoder.n_actuators != len(values):
            encoder = self._command_frames = CommandFrameEncoder(len(values))
        frame = encoder.encode(
            values, reply_to_seq=reply_to_seq & 0xFFFF, seq=self._seq, timestamp_us=self.now_us()
        )
        self.link.write(frame)
        self._seq = (self._seq + 1) & 0xFFFF

    def disarm(self) -> None:
        """Send :class:`Disarm` (actuators to zero, commands refused until re-armed)."""
        self.send(Disarm())

    def estop(self, reason: EStopReason = EStopReason.HOST_SAFETY) -> None:
        """Send an emergency stop."""
        self.send(EStop(reason))

    def time_sync(self, *, timeout_s: float = 0.5) -> TimeSyncResult:
        """One time-sync exchange; returns the round trip and the clock offset."""
        sent_us = self.now_us()
        self.send(TimeSyncRequest(sent_us))
        frame = self.wait_for(
            lambda f: isinstance(f.message, TimeSyncReply) and f.message.host_time_us == sent_us,
            timeout_s=timeout_s,
            what="TimeSyncReply",
        )
        received_us = self.now_us()
        reply = frame.message
        assert isinstance(reply, TimeSyncReply)
        return TimeSyncResult(
            round_trip_s=(received_us - sent_us) * 1e-6,
            offset_s=(reply.device_time_us - (sent_us + received_us) / 2) * 1e-6,
        )
