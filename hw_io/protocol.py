"""Frames of the rig protocol: header, CRC and COBS framing, and a streaming decoder.

A frame on the wire is ``COBS(header ‖ payload ‖ crc) ‖ 0x00`` where (all little-endian)

=======  ======  =====================================================================
offset   type    field
=======  ======  =====================================================================
0        u8      protocol version (:data:`PROTOCOL_VERSION`)
1        u8      message type (:class:`hw_io.messages.MessageType`)
2        u16     sequence number, per sender, +1 per frame, wraps at 65536
4        u32     sender's clock [µs], wraps every 2³² µs ≈ 71.6 min
8        ...     payload, layout fixed by the message type
8 + n    u16     CRC-16/CCITT-FALSE over bytes 0 … 7 + n
=======  ======  =====================================================================

The unencoded frame is at most :data:`MAX_FRAME_BYTES` bytes, so the encoded frame (without the
delimiter) is at most :data:`MAX_ENCODED_BYTES`. Encoding and decoding are pure functions;
:class:`StreamDecoder` turns an arbitrarily chunked byte stream into frames and never raises on
bad bytes — it counts them in :class:`DecoderStats`.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass

from hw_io.cobs import cobs_decode, cobs_encode, cobs_max_encoded_length
from hw_io.crc import crc16_ccitt_false
from hw_io.errors import CrcMismatch, FrameError, PayloadError
from hw_io.messages import MESSAGE_CLASSES, Message

_log = logging.getLogger(__name__)

#: Version byte of every frame header; bumped on any incompatible change.
PROTOCOL_VERSION = 2

#: Frame delimiter on the wire.
DELIMITER = b"\x00"

_HEADER = struct.Struct("<BBHI")

#: Message class by the raw type byte (a dict lookup instead of an enum call per frame).
_CLASS_BY_TYPE_BYTE: dict[int, type[Message]] = {int(t): c for t, c in MESSAGE_CLASSES.items()}
_CRC = struct.Struct("<H")

#: Header size [bytes].
HEADER_BYTES = _HEADER.size
#: CRC size [bytes].
CRC_BYTES = _CRC.size
#: Largest unencoded frame (header + payload + CRC) [bytes].
MAX_FRAME_BYTES = 256
#: Largest payload [bytes].
MAX_PAYLOAD_BYTES = MAX_FRAME_BYTES - HEADER_BYTES - CRC_BYTES
#: Largest COBS-encoded frame, without the delimiter [bytes].
MAX_ENCODED_BYTES = cobs_max_encoded_length(MAX_FRAME_BYTES)


@dataclass(frozen=True)
class Frame:
    """A decoded frame.

    Attributes
    ----------
    seq : int
        Sender's sequence number, 0 … 65535.
    timestamp_us : int
        Sender's clock at sending [µs], 0 … 2³² − 1 (wraps).
    message : Message
        The decoded message.
    version : int
        Protocol version byte of the frame.
    """

    seq: int
    timestamp_us: int
    message: Message
    version: int = PROTOCOL_VERSION


def encode_frame(message: Message, *, seq: int, timestamp_us: int) -> bytes:
    """Encode ``message`` as one wire frame, delimiter included.

    Parameters
    ----------
    message : Message
        Any message dataclass of :mod:`hw_io.messages`.
    seq : int
        Sequence number; taken modulo 65536.
    timestamp_us : int
        Sender clock [µs]; taken modulo 2³².

    Returns
    -------
    bytes
        ``COBS(header ‖ payload ‖ crc) ‖ 0x00``.

    Raises
    ------
    ValueError
        If the payload exceeds :data:`MAX_PAYLOAD_BYTES`.

    Examples
    --------
    >>> from hw_io.messages import Heartbeat
    >>> frame = encode_frame(Heartbeat(), seq=1, timestamp_us=2)
    >>> decode_frame(frame[:-1]).message
    Heartbeat(flags=<DeviceFlags.NONE: 0>)
    """
    payload = message.pack()
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise ValueError(
            f"{type(message).__name__} payload is {len(payload)} bytes; the maximum is "
            f"{MAX_PAYLOAD_BYTES}"
        )
    body = (
        _HEADER.pack(PROTOCOL_VERSION, int(message.TYPE), seq & 0xFFFF, timestamp_us & 0xFFFFFFFF)
        + payload
    )
    return cobs_encode(body + _CRC.pack(crc16_ccitt_false(body))) + DELIMITER


def decode_frame(encoded: bytes | bytearray | memoryview) -> Frame:
    """Decode one COBS-encoded frame (the bytes between two delimiters).

    Raises
    ------
    FrameError
        With ``reason`` ``"oversize"``, ``"cobs"``, ``"short"``, ``"crc"``, ``"version"``,
        ``"type"`` or ``"payload"`` (:class:`CrcMismatch`, :class:`CobsDecodeError` and
        :class:`PayloadError` are subclasses).
    """
    if len(encoded) > MAX_ENCODED_BYTES:
        raise FrameError(
            "oversize", f"encoded frame of {len(encoded)} bytes exceeds {MAX_ENCODED_BYTES}"
        )
    raw = cobs_decode(encoded)
    if len(raw) < HEADER_BYTES + CRC_BYTES:
        raise FrameError(
            "short",
            f"frame of {len(raw)} bytes is shorter than header + CRC ({HEADER_BYTES + CRC_BYTES})",
        )
    if len(raw) > MAX_FRAME_BYTES:
        raise FrameError("oversize", f"frame of {len(raw)} bytes exceeds {MAX_FRAME_BYTES}")
    body, (received,) = raw[:-CRC_BYTES], _CRC.unpack_from(raw, len(raw) - CRC_BYTES)
    computed = crc16_ccitt_false(body)
    if computed != received:
        raise CrcMismatch(received, computed)
    version, type_byte, seq, timestamp_us = _HEADER.unpack_from(body)
    if version != PROTOCOL_VERSION:
        raise FrameError(
            "version", f"protocol version {version}; this host speaks {PROTOCOL_VERSION}"
        )
    cls = _CLASS_BY_TYPE_BYTE.get(type_byte)
    if cls is None:
        raise FrameError("type", f"unknown message type 0x{type_byte:02X}")
    try:
        message = cls.unpack(body[HEADER_BYTES:])
    except (struct.error, ValueError) as exc:
        raise PayloadError(cls.TYPE, f"{cls.TYPE.name}: {exc}") from exc
    return Frame(seq, timestamp_us, message, version)


@dataclass(frozen=True)
class DecoderStats:
    """Counters of a :class:`StreamDecoder` at one moment.

    Attributes
    ----------
    bytes_in : int
        Bytes fed.
    frames_ok : int
        Frames accepted.
    crc_errors : int
        Frames rejected by the CRC.
    cobs_errors : int
        Frames that were not valid COBS.
    malformed : int
        Frames too short, of an unknown type or version, or with a payload not fitting its type.
    oversize_frames : int
        Runs of more than :data:`MAX_ENCODED_BYTES` bytes without a delimiter (discarded up to
        the next delimiter).
    resyncs : int
        Times the decoder threw bytes away and restarted at the next delimiter (every rejected
        frame counts once).
    seq_gaps : int
        Frames missing between accepted frames, from their sequence numbers.
    empty_frames : int
        Back-to-back delimiters (harmless; senders may use them as preamble).
    """

    bytes_in: int = 0
    frames_ok: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    malformed: int = 0
    oversize_frames: int = 0
    resyncs: int = 0
    seq_gaps: int = 0
    empty_frames: int = 0

    @property
    def rejected(self) -> int:
        """Frames thrown away for any reason."""
        return self.crc_errors + self.cobs_errors + self.malformed + self.oversize_frames


_STAT_FIELDS = tuple(DecoderStats.__dataclass_fields__)


class StreamDecoder:
    """Split a byte stream into frames and decode them, resynchronising after garbage.

    Feed it whatever the transport returned, in any chunking; it returns the frames completed by
    that chunk. Bad bytes never raise: they are dropped up to the next delimiter and counted in
    :attr:`stats` (a frozen :class:`DecoderStats`). Sequence gaps are counted against the previous
    accepted frame; a jump backwards or by 32768 or more is taken as the peer restarting, not as
    a gap. Bytes before the first delimiter belong to the first frame, so a sender starts (and
    restarts) its stream with a delimiter.

    Examples
    --------
    >>> from hw_io.messages import Heartbeat
    >>> wire = encode_frame(Heartbeat(), seq=7, timestamp_us=0)
    >>> dec = StreamDecoder()
    >>> dec.feed(b"garbage\\x00" + wire[:3]), [f.seq for f in dec.feed(wire[3:])]
    ([], [7])
    >>> dec.stats.resyncs
    1
    """

    def __init__(self) -> None:
        self._counts = dict.fromkeys(_STAT_FIELDS, 0)
        self._buffer = bytearray()
        self._discarding = False
        self._last_seq: int | None = None

    @property
    def stats(self) -> DecoderStats:
        """The counters so far."""
        return DecoderStats(**self._counts)

    def reset_sequence(self) -> None:
        """Forget the last sequence number (e.g. after the peer restarted)."""
        self._last_seq = None

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        """Consume ``data`` and return the frames it completed, in order."""
        self._counts["bytes_in"] += len(data)
        frames: list[Frame] = []
        view = bytes(data)
        start = 0
        while True:
            end = view.find(0, start)
            if end == -1:
                self._append(view[start:])
                return frames
            if not self._buffer and not self._discarding and 0 < end - start <= MAX_ENCODED_BYTES:
                # A whole frame inside this chunk (the usual case): decode it in place, without
                # the copy into and out of the partial-frame buffer.
                frame = self._decode(view[start:end])
                start = end + 1
                if frame is not None:
                    frames.append(frame)
                continue
            self._append(view[start:end])
            start = end + 1
            if self._discarding:
                self._discarding = False
                self._buffer.clear()
                continue
            if not self._buffer:
                self._counts["empty_frames"] += 1
                continue
            frame = self._decode(bytes(self._buffer))
            self._buffer.clear()
            if frame is not None:
                frames.append(frame)

    def _append(self, chunk: bytes) -> None:
        if self._discarding or not chunk:
            return
        self._buffer += chunk
        if len(self._buffer) > MAX_ENCODED_BYTES:
            self._counts["oversize_frames"] += 1
            self._counts["resyncs"] += 1
            self._buffer.clear()
            self._discarding = True

    def _decode(self, encoded: bytes) -> Frame | None:
        try:
            frame = decode_frame(encoded)
        except CrcMismatch:
            self._counts["crc_errors"] += 1
        except FrameError as exc:
            if exc.reason == "cobs":
                self._counts["cobs_errors"] += 1
            elif exc.reason == "oversize":
                self._counts["oversize_frames"] += 1
            else:
                self._counts["malformed"] += 1
            _log.debug("dropped frame: %s", exc)
        else:
            if self._last_seq is not None:
                gap = (frame.seq - self._last_seq - 1) & 0xFFFF
                if gap < 0x8000:
                    self._counts["seq_gaps"] += gap
                else:
                    _log.debug("sequence restarted: %d after %d", frame.seq, self._last_seq)
            self._last_seq = frame.seq
            self._counts["frames_ok"] += 1
            return frame
        self._counts["resyncs"] += 1
        return None
