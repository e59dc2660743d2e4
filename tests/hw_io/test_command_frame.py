"""The preallocated actuator-command frame: the same bytes and checks as encode_frame."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hw_io.command_frame import CommandFrameEncoder
from hw_io.messages import ActuatorCommand
from hw_io.protocol import StreamDecoder, encode_frame
from hw_io.session import RigSession

_F32_MAX = 3.4028234663852886e38
_finite_f32 = st.floats(-_F32_MAX, _F32_MAX, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(
    values=st.lists(_finite_f32, min_size=1, max_size=8),
    reply=st.integers(0, 0xFFFF),
    seq=st.integers(0, 3 * 0xFFFF),
    stamp=st.integers(0, 3 * 0xFFFFFFFF),
)
def test_bytes_equal_encode_frame(values: list[float], reply: int, seq: int, stamp: int) -> None:
    enc = CommandFrameEncoder(len(values))
    expected = encode_frame(ActuatorCommand(reply, tuple(values)), seq=seq, timestamp_us=stamp)
    assert enc.encode(values, reply_to_seq=reply, seq=seq, timestamp_us=stamp) == expected
    # The buffer is reused: a second, different frame is not polluted by the first.
    again = encode_frame(ActuatorCommand(0, (0.0,) * len(values)), seq=1, timestamp_us=2)
    assert enc.encode([0.0] * len(values), reply_to_seq=0, seq=1, timestamp_us=2) == again


def test_refuses_what_actuator_command_refuses() -> None:
    enc = CommandFrameEncoder(2)
    for bad in ([math.nan, 0.0], [0.0, math.inf], [-math.inf, 1.0]):
        with pytest.raises(ValueError, match="finite"):
            enc.encode(bad, reply_to_seq=0, seq=0, timestamp_us=0)
    with pytest.raises(OverflowError):  # finite, but beyond float32 (it would become inf)
        enc.encode([1e300, 0.0], reply_to_seq=0, seq=0, timestamp_us=0)
    with pytest.raises(ValueError, match="2 commands"):
        enc.encode([1.0], reply_to_seq=0, seq=0, timestamp_us=0)
    with pytest.raises(ValueError, match="reply_to_seq"):
        enc.encode([1.0, 2.0], reply_to_seq=70000, seq=0, timestamp_us=0)
    with pytest.raises(ValueError, match="n_actuators"):
        CommandFrameEncoder(0)


class _Capture:
    """A ByteChannel that keeps what was written."""

    def __init__(self) -> None:
        self.written = bytearray()

    def read_available(self) -> bytes:
        return b""

    def wait_readable(self, timeout_s: float) -> bool:
        return False

    def write(self, data: bytes) -> None:
        self.written += data

    def close(self) -> None:
        pass


def test_session_commands_decode_with_consecutive_sequence_numbers() -> None:
    link = _Capture()
    session = RigSession(link, clock_ns=lambda: 5_000_000, heartbeat_interval_s=None)
    session.command([0.5], reply_to_seq=70_000)  # masked to 16 bits, as before
    session.command([-1.25], reply_to_seq=3)
    with pytest.raises(ValueError, match="finite"):
        session.command([math.nan], reply_to_seq=4)  # nothing sent, no sequence number used
    session.command([2.0, 3.0], reply_to_seq=5)  # another actuator count
    frames = StreamDecoder().feed(bytes(link.written))
    assert [f.seq for f in frames] == [0, 1, 2]
    assert [f.message for f in frames] == [
        ActuatorCommand(70_000 & 0xFFFF, (0.5,)),
        ActuatorCommand(3, (-1.25,)),
        ActuatorCommand(5, (2.0, 3.0)),
    ]
