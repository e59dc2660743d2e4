"""Actuator-command frames packed into a preallocated buffer (the runner's per-tick frame).

:func:`hw_io.protocol.encode_frame` builds a message object, packs header and payload into
new bytes and concatenates them; for the one frame the control loop sends every tick,
:class:`CommandFrameEncoder` packs header, payload and CRC with :meth:`struct.Struct.pack_into`
into a buffer made once for the rig's actuator count. The bytes are the same as
``encode_frame(ActuatorCommand(reply_to_seq, values), seq=..., timestamp_us=...)``, and so are
the checks: every value finite (NaN and ±inf refused; a finite value beyond the float32 range
is refused by :mod:`struct`).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from hw_io.cobs import cobs_encode
from hw_io.crc import crc16_ccitt_false
from hw_io.messages import MessageType
from hw_io.protocol import CRC_BYTES, DELIMITER, MAX_PAYLOAD_BYTES, PROTOCOL_VERSION

_CRC = struct.Struct("<H")


class CommandFrameEncoder:
    """Encode :class:`hw_io.messages.ActuatorCommand` frames for ``n_actuators`` values.

    Parameters
    ----------
    n_actuators : int
        Values per command, 1 … 255 (the handshake's actuator count).

    Examples
    --------
    >>> from hw_io.messages import ActuatorCommand
    >>> from hw_io.protocol import encode_frame
    >>> enc = CommandFrameEncoder(1)
    >>> wire = enc.encode([0.25], reply_to_seq=7, seq=3, timestamp_us=1000)
    >>> wire == encode_frame(ActuatorCommand(7, (0.25,)), seq=3, timestamp_us=1000)
    True
    """

    def __init__(self, n_actuators: int) -> None:
        n = int(n_actuators)
        if not 1 <= n <= 255 or 3 + 4 * n > MAX_PAYLOAD_BYTES:
            raise ValueError(f"n_actuators must be in 1..255; got {n_actuators!r}")
        self.n_actuators = n
        # Header <BBHI> then the payload <HB nf>: little-endian, no padding between them.
        self._body = struct.Struct(f"<BBHIHB{n}f")
        self._buffer = bytearray(self._body.size + CRC_BYTES)
        self._body_view = memoryview(self._buffer)[: self._body.size]
        self._type = int(MessageType.ACTUATOR_COMMAND)

    def encode(
        self, values: Sequence[float], *, reply_to_seq: int, seq: int, timestamp_us: int
    ) -> bytes:
        """One wire frame, delimiter included: ``COBS(header ‖ payload ‖ crc) ‖ 0x00``.

        Parameters
        ----------
        values : sequence of float
            The commands in SI units, ``n_actuators`` of them, all finite.
        reply_to_seq : int
            Sequence number of the sample the command answers, 0 … 65535.
        seq, timestamp_us : int
            The sender's sequence number (modulo 65536) and clock [µs] (modulo 2³²).

        Raises
        ------
        ValueError
            If the count is wrong, a value is not finite or ``reply_to_seq`` is out of range.
        OverflowError
            If a finite value does not fit a float32.
        """
        if len(values) != self.n_actuators:
            raise ValueError(
                f"values must hold {self.n_actuators} commands (one per actuator); "
                f"got {len(values)}"
            )
        if not all(map(math.isfinite, values)):
            raise ValueError(f"values must be finite; got {list(values)}")
        if not 0 <= reply_to_seq <= 0xFFFF:
            raise ValueError(f"reply_to_seq must be in [0, 65535]; got {reply_to_seq}")
        body = self._body
        body.pack_into(
            self._buffer,
            0,
            PROTOCOL_VERSION,
            self._type,
            seq & 0xFFFF,
            timestamp_us & 0xFFFFFFFF,
            reply_to_seq,
            self.n_actuators,
            *values,
        )
        _CRC.pack_into(self._buffer, body.size, crc16_ccitt_false(self._body_view))
        return cobs_encode(self._buffer) + DELIMITER
