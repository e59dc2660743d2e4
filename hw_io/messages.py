"""The messages of the rig protocol: one frozen dataclass per message type, with fixed layouts.

Every payload is little-endian with the layout given in each class's ``LAYOUT`` (documented byte
by byte in ``docs/protocol.md``). ``f32`` values are IEEE-754 single precision, so a float sent
and received comes back rounded to float32. A string ``str8`` is one length byte ``n`` followed
by ``n`` bytes of UTF-8.

:data:`SCHEMA_HASH` is the CRC-32 of a canonical text listing every message's type number, name
and layout; host and device exchange it in the handshake, so a firmware built from another
version of this schema is refused even when the protocol version number was not bumped.
"""

from __future__ import annotations

import enum
import math
import struct
import zlib
from dataclasses import dataclass
from typing import ClassVar, Self

from hw_io.errors import PayloadError
from hw_io.heartbeat import HOST_HEARTBEAT_INTERVAL_S, HOST_LOST_TIMEOUT_S


class MessageType(enum.IntEnum):
    """The type byte of a frame header."""

    HELLO_REQUEST = 0x01
    HELLO = 0x02
    SENSOR_SAMPLE = 0x10
    ACTUATOR_COMMAND = 0x11
    ARM = 0x20
    DISARM = 0x21
    ESTOP = 0x22
    FAULT_REPORT = 0x30
    HEARTBEAT = 0x40
    TIME_SYNC_REQUEST = 0x50
    TIME_SYNC_REPLY = 0x51


class DeviceFlags(enum.IntFlag):
    """Device state bits carried by sensor samples, heartbeats and fault reports."""

    NONE = 0
    ARMED = 0x01
    FAULT_LATCHED = 0x02
    ESTOP = 0x04
    SATURATED = 0x08


class FaultCode(enum.IntEnum):
    """Why the device reports a fault."""

    WATCHDOG = 1
    SOFT_LIMIT = 2
    ESTOP_REQUESTED = 3
    COMMAND_WHILE_DISARMED = 4
    BAD_COMMAND = 5
    OVERRUN = 6
    HOST_LOST = 7


class EStopReason(enum.IntEnum):
    """Why the host requests an emergency stop."""

    OPERATOR = 1
    HOST_SAFETY = 2


_U8 = struct.Struct("<B")
#: The largest value of a u32 wire field.
_U32_MAX = 0xFFFF_FFFF
_F32 = struct.Struct("<f")

#: Every flags byte as a :class:`DeviceFlags`, so decoding a sample builds no enum.
_DEVICE_FLAGS: tuple[DeviceFlags, ...] = tuple(DeviceFlags(i) for i in range(256))

#: ``n × f32`` layouts by ``n`` (0 … 255).
_F32_ARRAYS: tuple[struct.Struct, ...] = tuple(struct.Struct(f"<{n}f") for n in range(256))


def _u32_microseconds(seconds: float, field: str) -> int:
    """``seconds`` as the u32 µs of the wire; :class:`PayloadError` when it does not fit.

    Only what the wire can carry is checked here (the codec round-trips any such value); whether
    an announced heartbeat is sensible is the session's and the emulator's check
    (:func:`hw_io.heartbeat.heartbeat_announcement_problem`).
    """
    us = round(seconds * 1e6) if math.isfinite(seconds) else -1
    if not 0 <= us <= _U32_MAX or (seconds > 0 and us == 0):
        raise PayloadError(
            MessageType.HELLO,
            f"{field} must be finite and in [1e-06, {_U32_MAX * 1e-6:g}] s (u32 µs) or 0; "
            f"got {seconds!r}",
        )
    return us


def _pack_str8(text: str, field: str) -> bytes:
    raw = text.encode("utf-8")
    if len(raw) > 255:
        raise ValueError(f"{field} must encode to at most 255 UTF-8 bytes; got {len(raw)}")
    return _U8.pack(len(raw)) + raw


class _Reader:
    """Sequential reader over a payload that raises :class:`PayloadError` on any overrun."""

    def __init__(self, payload: bytes, message_type: MessageType) -> None:
        self.payload = payload
        self.pos = 0
        self.message_type = message_type

    def take(self, fmt: struct.Struct) -> tuple:
        end = self.pos + fmt.size
        if end > len(self.payload):
            raise PayloadError(
                self.message_type,
                f"{self.message_type.name} payload of {len(self.payload)} bytes ends inside a field "
                f"at byte {self.pos}",
            )
        values = fmt.unpack_from(self.payload, self.pos)
        self.pos = end
        return values

    def str8(self) -> str:
        (n,) = self.take(_U8)
        raw = self.take(struct.Struct(f"<{n}s"))[0]
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise PayloadError(
                self.message_type, f"invalid UTF-8 string at byte {self.pos - n}"
            ) from exc

    def f32s(self, n: int) -> tuple[float, ...]:
        return self.take(struct.Struct(f"<{n}f"))

    def done(self) -> None:
        if self.pos != len(self.payload):
            raise PayloadError(
                self.message_type,
                f"{self.message_type.name} payload has {len(self.payload) - self.pos} extra bytes",
            )


def _f32_tuple(values: object, field: str, *, finite: bool) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)  # type: ignore[attr-defined]
    except TypeError as exc:
        raise TypeError(f"{field} must be a sequence of floats; got {values!r}") from exc
    if len(out) > 255:
        raise ValueError(f"{field} may hold at most 255 values; got {len(out)}")
    if finite and not all(math.isfinite(v) for v in out):
        raise ValueError(f"{field} must be finite; got {list(out)}")
    return out


@dataclass(frozen=True)
class HelloRequest:
    """Host → device: start of the handshake; the device answers with :class:`Hello`.

    Attributes
    ----------
    protocol_version : int
        The host's protocol version.
    schema_hash : int
        The host's :data:`SCHEMA_HASH`.
    """

    TYPE: ClassVar[MessageType] = MessageType.HELLO_REQUEST
    LAYOUT: ClassVar[str] = "u8 protocol_version, u32 schema_hash"
    _S: ClassVar[struct.Struct] = struct.Struct("<BI")

    protocol_version: int
    schema_hash: int

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return self._S.pack(self.protocol_version, self.schema_hash)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        version, schema = r.take(cls._S)
        r.done()
        return cls(version, schema)


@dataclass(frozen=True)
class ChannelInfo:
    """One sensor or actuator channel announced in the handshake.

    Attributes
    ----------
    name : str
        Signal name, as the rig's ``output_names`` / ``input_names``.
    unit : str
        SI unit (``"rad"``, ``"m"``, ``"m/s"``, ``"V"``, ``"N"``, ``"N*m"``).
    lo, hi : float
        Actuator range (commands outside it are refused); ``-inf, inf`` for sensors.
    """

    name: str
    unit: str
    lo: float = -math.inf
    hi: float = math.inf


@dataclass(frozen=True)
class Hello:
    """Device → host: the handshake answer describing the rig.

    Attributes
    ----------
    protocol_version : int
        The device's protocol version.
    schema_hash : int
        The device firmware's message schema hash.
    rig : str
        Rig name (``"pendulum"``, ``"macha"``, ``"tora"``).
    sample_rate_hz : float
        Rate at which the device sends sensor samples [Hz].
    watchdog_timeout_s : float
        Command watchdog of the device [s]: no valid command for longer ⇒ actuators to zero and
        a latched fault.
    sensors : tuple of ChannelInfo
        Sensor channels, in the order of the values in :class:`SensorSample`.
    actuators : tuple of ChannelInfo
        Actuator channels with their ranges, in the order of :class:`ActuatorCommand` values.
    heartbeat_interval_s : float
        Period [s] at which the device expects host heartbeats (the host sends at least this
        often; ``docs/protocol.md`` section 3.1).
    host_lost_timeout_s : float
        The device declares the host lost after this long [s] without a heartbeat, and refuses
        ``Arm`` from a host whose last heartbeat is older. A host refuses a Hello whose timeout
        is shorter than two intervals.
    """

    TYPE: ClassVar[MessageType] = MessageType.HELLO
    LAYOUT: ClassVar[str] = (
        "u8 protocol_version, u32 schema_hash, f32 sample_rate_hz, u32 watchdog_timeout_us, "
        "u32 heartbeat_interval_us, u32 host_lost_timeout_us, str8 rig, u8 n_sensors, n_sensors*(str8 name, str8 unit), "
        "u8 n_actuators, n_actuators*(str8 name, str8 unit, f32 lo, f32 hi)"
    )
    _HEAD: ClassVar[struct.Struct] = struct.Struct("<BIfIII")
    _RANGE: ClassVar[struct.Struct] = struct.Struct("<ff")

    protocol_version: int
    schema_hash: int
    rig: str
    sample_rate_hz: float
    watchdog_timeout_s: float
    sensors: tuple[ChannelInfo, ...]
    actuators: tuple[ChannelInfo, ...]
    heartbeat_interval_s: float = HOST_HEARTBEAT_INTERVAL_S
    host_lost_timeout_s: float = HOST_LOST_TIMEOUT_S

    def pack(self) -> bytes:
        """Return the payload bytes."""
        parts = [
            self._HEAD.pack(
                self.protocol_version,
                self.schema_hash,
                self.sample_rate_hz,
                _u32_microseconds(self.watchdog_timeout_s, "watchdog_timeout_s"),
                _u32_microseconds(self.heartbeat_interval_s, "heartbeat_interval_s"),
                _u32_microseconds(self.host_lost_timeout_s, "host_lost_timeout_s"),
            ),
            _pack_str8(self.rig, "rig"),
            _U8.pack(len(self.sensors)),
        ]
        for ch in self.sensors:
            parts += [_pack_str8(ch.name, "sensor name"), _pack_str8(ch.unit, "sensor unit")]
        parts.append(_U8.pack(len(self.actuators)))
        for ch in self.actuators:
            parts += [
                _pack_str8(ch.name, "actuator name"),
                _pack_str8(ch.unit, "actuator unit"),
                self._RANGE.pack(ch.lo, ch.hi),
            ]
        return b"".join(parts)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        version, schema, rate, watchdog_us, heartbeat_us, lost_us = r.take(cls._HEAD)
        rig = r.str8()
        (n_sensors,) = r.take(_U8)
        sensors = tuple(ChannelInfo(r.str8(), r.str8()) for _ in range(n_sensors))
        (n_actuators,) = r.take(_U8)
        actuators = []
        for _ in range(n_actuators):
            name, unit = r.str8(), r.str8()
            lo, hi = r.take(cls._RANGE)
            actuators.append(ChannelInfo(name, unit, lo, hi))
        r.done()
        return cls(
            version,
            schema,
            rig,
            rate,
            watchdog_us * 1e-6,
            sensors,
            tuple(actuators),
            heartbeat_us * 1e-6,
            lost_us * 1e-6,
        )


@dataclass(frozen=True)
class SensorSample:
    """Device → host: one sample of every sensor, taken at the frame's timestamp.

    Attributes
    ----------
    flags : DeviceFlags
        Device state when the sample was taken.
    values : tuple of float
        Sensor readings in SI units, ordered as the handshake's ``sensors`` (float32 on the wire).
    """

    TYPE: ClassVar[MessageType] = MessageType.SENSOR_SAMPLE
    LAYOUT: ClassVar[str] = "u8 flags, u8 n, n*f32 values"
    _HEAD: ClassVar[struct.Struct] = struct.Struct("<BB")

    flags: DeviceFlags
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "flags", DeviceFlags(int(self.flags) & 0xFF))
        object.__setattr__(self, "values", _f32_tuple(self.values, "values", finite=False))

    def pack(self) -> bytes:
        """Return the payload bytes."""
        n = len(self.values)
        return self._HEAD.pack(int(self.flags), n) + _F32_ARRAYS[n].pack(*self.values)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout.

        The sample is the message of every control tick: a payload of the right length is
        unpacked in one step, without re-checking the floats it produced.
        """
        if len(payload) >= 2 and len(payload) == 2 + 4 * payload[1]:
            sample = object.__new__(cls)
            object.__setattr__(sample, "flags", _DEVICE_FLAGS[payload[0]])
            object.__setattr__(sample, "values", _F32_ARRAYS[payload[1]].unpack_from(payload, 2))
            return sample
        r = _Reader(payload, cls.TYPE)
        flags, n = r.take(cls._HEAD)
        values = r.f32s(n)
        r.done()
        return cls(DeviceFlags(flags), values)


@dataclass(frozen=True)
class ActuatorCommand:
    """Host → device: actuator values, held by the device until the next command (ZOH).

    Only a valid command frame feeds the device's watchdog.

    Attributes
    ----------
    reply_to_seq : int
        Sequence number of the sensor sample this command was computed from (for latency
        measurement on the device and in logs).
    values : tuple of float
        Commands in SI units, ordered as the handshake's ``actuators``; must be finite.
    """

    TYPE: ClassVar[MessageType] = MessageType.ACTUATOR_COMMAND
    LAYOUT: ClassVar[str] = "u16 reply_to_seq, u8 n, n*f32 values"
    _HEAD: ClassVar[struct.Struct] = struct.Struct("<HB")

    reply_to_seq: int
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if not 0 <= int(self.reply_to_seq) <= 0xFFFF:
            raise ValueError(f"reply_to_seq must be in [0, 65535]; got {self.reply_to_seq}")
        object.__setattr__(self, "values", _f32_tuple(self.values, "values", finite=True))

    def pack(self) -> bytes:
        """Return the payload bytes."""
        n = len(self.values)
        return self._HEAD.pack(self.reply_to_seq, n) + _F32_ARRAYS[n].pack(*self.values)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout or a
        value is not finite."""
        if len(payload) >= 3 and len(payload) == 3 + 4 * payload[2]:
            values = _F32_ARRAYS[payload[2]].unpack_from(payload, 3)
            if all(math.isfinite(v) for v in values):
                command = object.__new__(cls)
                object.__setattr__(command, "reply_to_seq", payload[0] | payload[1] << 8)
                object.__setattr__(command, "values", values)
                return command
        r = _Reader(payload, cls.TYPE)
        seq, n = r.take(cls._HEAD)
        values = r.f32s(n)
        r.done()
        if not all(math.isfinite(v) for v in values):
            raise PayloadError(cls.TYPE, f"non-finite actuator command {list(values)}")
        return cls(seq, values)


@dataclass(frozen=True)
class _Empty:
    """A message without payload."""

    LAYOUT: ClassVar[str] = "(empty)"

    def pack(self) -> bytes:
        """Return the (empty) payload."""
        return b""

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; it must be empty."""
        r = _Reader(payload, cls.TYPE)  # type: ignore[attr-defined]
        r.done()
        return cls()


@dataclass(frozen=True)
class Arm(_Empty):
    """Host → device: enable the actuators and clear a latched fault (re-arm)."""

    TYPE: ClassVar[MessageType] = MessageType.ARM


@dataclass(frozen=True)
class Disarm(_Empty):
    """Host → device: actuators to zero; further commands are refused until :class:`Arm`."""

    TYPE: ClassVar[MessageType] = MessageType.DISARM


@dataclass(frozen=True)
class EStop:
    """Host → device: emergency stop; actuators to zero and a latched fault.

    Attributes
    ----------
    reason : EStopReason
        Why the host stops.
    """

    TYPE: ClassVar[MessageType] = MessageType.ESTOP
    LAYOUT: ClassVar[str] = "u8 reason"

    reason: EStopReason = EStopReason.HOST_SAFETY

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return _U8.pack(int(self.reason))

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        (reason,) = r.take(_U8)
        r.done()
        try:
            return cls(EStopReason(reason))
        except ValueError as exc:
            raise PayloadError(cls.TYPE, f"unknown e-stop reason {reason}") from exc


@dataclass(frozen=True)
class FaultReport:
    """Device → host: a fault was detected (and, unless noted, latched).

    Attributes
    ----------
    code : FaultCode
        What happened.
    flags : DeviceFlags
        Device state after the fault.
    channel : int
        Index of the state/channel involved (e.g. which soft limit), ``255`` if none.
    value : float
        The offending value in SI units (e.g. the angle that crossed the limit), NaN if none.
    """

    TYPE: ClassVar[MessageType] = MessageType.FAULT_REPORT
    LAYOUT: ClassVar[str] = "u8 code, u8 flags, u8 channel, f32 value"
    _S: ClassVar[struct.Struct] = struct.Struct("<BBBf")

    code: FaultCode
    flags: DeviceFlags
    channel: int = 255
    value: float = math.nan

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return self._S.pack(int(self.code), int(self.flags), self.channel, self.value)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        code, flags, channel, value = r.take(cls._S)
        r.done()
        try:
            return cls(FaultCode(code), DeviceFlags(flags), channel, value)
        except ValueError as exc:
            raise PayloadError(cls.TYPE, f"unknown fault code {code}") from exc


@dataclass(frozen=True)
class Heartbeat:
    """Either direction: I am alive. Never feeds the device's command watchdog.

    Attributes
    ----------
    flags : DeviceFlags
        Sender's state (the host sends ``NONE``).
    """

    TYPE: ClassVar[MessageType] = MessageType.HEARTBEAT
    LAYOUT: ClassVar[str] = "u8 flags"

    flags: DeviceFlags = DeviceFlags.NONE

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return _U8.pack(int(self.flags))

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        (flags,) = r.take(_U8)
        r.done()
        return cls(DeviceFlags(flags))


@dataclass(frozen=True)
class TimeSyncRequest:
    """Host → device: the device answers at once with :class:`TimeSyncReply`.

    Attributes
    ----------
    host_time_us : int
        Host clock when sent [µs] (any epoch; echoed back).
    """

    TYPE: ClassVar[MessageType] = MessageType.TIME_SYNC_REQUEST
    LAYOUT: ClassVar[str] = "u64 host_time_us"
    _S: ClassVar[struct.Struct] = struct.Struct("<Q")

    host_time_us: int

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return self._S.pack(self.host_time_us)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        (host_us,) = r.take(cls._S)
        r.done()
        return cls(host_us)


@dataclass(frozen=True)
class TimeSyncReply:
    """Device → host: answer to :class:`TimeSyncRequest`.

    The host estimates the device clock offset as
    ``device_time_us − (host_sent_us + host_received_us) / 2`` (Cristian's algorithm) and the
    round-trip time as ``host_received_us − host_time_us``.

    Attributes
    ----------
    host_time_us : int
        The request's host time, echoed [µs].
    device_time_us : int
        Device clock when the request was handled [µs] (64-bit, does not wrap).
    """

    TYPE: ClassVar[MessageType] = MessageType.TIME_SYNC_REPLY
    LAYOUT: ClassVar[str] = "u64 host_time_us, u64 device_time_us"
    _S: ClassVar[struct.Struct] = struct.Struct("<QQ")

    host_time_us: int
    device_time_us: int

    def pack(self) -> bytes:
        """Return the payload bytes."""
        return self._S.pack(self.host_time_us, self.device_time_us)

    @classmethod
    def unpack(cls, payload: bytes) -> Self:
        """Parse a payload; raises :class:`PayloadError` if it does not fit the layout."""
        r = _Reader(payload, cls.TYPE)
        host_us, device_us = r.take(cls._S)
        r.done()
        return cls(host_us, device_us)


Message = (
    HelloRequest
    | Hello
    | SensorSample
    | ActuatorCommand
    | Arm
    | Disarm
    | EStop
    | FaultReport
    | Heartbeat
    | TimeSyncRequest
    | TimeSyncReply
)

#: Message class by type byte.
MESSAGE_CLASSES: dict[MessageType, type[Message]] = {
    cls.TYPE: cls
    for cls in (
        HelloRequest,
        Hello,
        SensorSample,
        ActuatorCommand,
        Arm,
        Disarm,
        EStop,
        FaultReport,
        Heartbeat,
        TimeSyncRequest,
        TimeSyncReply,
    )
}


def schema_text() -> str:
    """Return the canonical schema description hashed into :data:`SCHEMA_HASH`.

    One line per message type, ``0xTT Name: layout``, sorted by type byte.
    """
    return "\n".join(
        f"0x{int(t):02X} {cls.__name__}: {cls.LAYOUT}" for t, cls in sorted(MESSAGE_CLASSES.items())
    )


#: CRC-32 (zlib) of :func:`schema_text`, exchanged in the handshake.
SCHEMA_HASH: int = zlib.crc32(schema_text().encode("utf-8"))
