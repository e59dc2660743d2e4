"""Frames and the streaming decoder: round trips under arbitrary chunking, corruption, fuzzing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hw_io.crc import crc16_ccitt_false
from hw_io.errors import CrcMismatch, FrameError, PayloadError
from hw_io.messages import (
    SCHEMA_HASH,
    ActuatorCommand,
    Arm,
    ChannelInfo,
    DeviceFlags,
    Disarm,
    EStop,
    EStopReason,
    FaultCode,
    FaultReport,
    Heartbeat,
    Hello,
    HelloRequest,
    SensorSample,
    TimeSyncReply,
    TimeSyncRequest,
    schema_text,
)
from hw_io.protocol import (
    HEADER_BYTES,
    MAX_ENCODED_BYTES,
    MAX_PAYLOAD_BYTES,
    PROTOCOL_VERSION,
    StreamDecoder,
    decode_frame,
    encode_frame,
)

f32 = st.floats(width=32, allow_nan=False)
f32_finite = st.floats(width=32, allow_nan=False, allow_infinity=False)
name = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=8)
flags = st.integers(0, 15).map(DeviceFlags)

messages = st.one_of(
    st.builds(HelloRequest, st.integers(0, 255), st.integers(0, 2**32 - 1)),
    st.builds(
        Hello,
        st.integers(0, 255),
        st.integers(0, 2**32 - 1),
        name,
        f32_finite,
        st.integers(0, 2**32 - 1).map(lambda us: us * 1e-6),
        st.lists(st.builds(ChannelInfo, name, name), max_size=4).map(tuple),
        st.lists(st.builds(ChannelInfo, name, name, f32, f32), max_size=3).map(tuple),
        st.integers(0, 2**32 - 1).map(lambda us: us * 1e-6),
        st.integers(0, 2**32 - 1).map(lambda us: us * 1e-6),
    ).filter(lambda hello: len(hello.pack()) <= MAX_PAYLOAD_BYTES),  # 4-byte UTF-8 can overflow
    st.builds(SensorSample, flags, st.lists(f32, max_size=40).map(tuple)),
    st.builds(
        ActuatorCommand, st.integers(0, 0xFFFF), st.lists(f32_finite, max_size=40).map(tuple)
    ),
    st.just(Arm()),
    st.just(Disarm()),
    st.sampled_from(EStopReason).map(EStop),
    st.builds(FaultReport, st.sampled_from(FaultCode), flags, st.integers(0, 255), f32),
    st.builds(Heartbeat, flags),
    st.builds(TimeSyncRequest, st.integers(0, 2**64 - 1)),
    st.builds(TimeSyncReply, st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1)),
)


def _same(a: object, b: object) -> bool:
    """Equality that treats NaN == NaN (a FaultReport without a value carries NaN)."""
    if isinstance(a, FaultReport) and isinstance(b, FaultReport) and math.isnan(a.value):
        return math.isnan(b.value) and (a.code, a.flags, a.channel) == (b.code, b.flags, b.channel)
    return a == b


@given(messages, st.integers(0, 0xFFFF), st.integers(0, 2**32 - 1))
def test_frame_round_trip(message, seq: int, timestamp_us: int) -> None:
    wire = encode_frame(message, seq=seq, timestamp_us=timestamp_us)
    assert wire.endswith(b"\x00") and 0 not in wire[:-1]
    assert len(wire) - 1 <= MAX_ENCODED_BYTES
    frame = decode_frame(wire[:-1])
    assert (frame.seq, frame.timestamp_us, frame.version) == (seq, timestamp_us, PROTOCOL_VERSION)
    assert _same(frame.message, message)


@settings(suppress_health_check=[HealthCheck.too_slow], max_examples=150)
@given(st.lists(messages, min_size=1, max_size=12), st.data())
def test_stream_decoder_any_chunking(batch, data) -> None:
    wire = b"\x00" + b"".join(
        encode_frame(m, seq=i, timestamp_us=1000 * i) for i, m in enumerate(batch)
    )
    cuts = sorted(data.draw(st.lists(st.integers(0, len(wire)), max_size=20)))
    decoder = StreamDecoder()
    out = []
    for lo, hi in zip([0, *cuts], [*cuts, len(wire)], strict=True):
        out += decoder.feed(wire[lo:hi])
    assert [f.seq for f in out] == list(range(len(batch)))
    assert all(_same(f.message, m) for f, m in zip(out, batch, strict=True))
    stats = decoder.stats
    assert stats.rejected == 0 and stats.seq_gaps == 0 and stats.bytes_in == len(wire)


def test_header_layout_is_little_endian_byte_by_byte() -> None:
    # Documented layout (docs/protocol.md): version, type, seq u16 LE, timestamp u32 LE, payload,
    # CRC-16 LE over everything before it.
    from hw_io.cobs import cobs_decode

    raw = cobs_decode(
        encode_frame(Heartbeat(DeviceFlags.ARMED), seq=0x1234, timestamp_us=0xA1B2C3D4)[:-1]
    )
    assert raw[:HEADER_BYTES] == bytes([PROTOCOL_VERSION, 0x40, 0x34, 0x12, 0xD4, 0xC3, 0xB2, 0xA1])
    assert raw[HEADER_BYTES] == 0x01
    assert int.from_bytes(raw[-2:], "little") == crc16_ccitt_false(raw[:-2])


def test_sensor_sample_payload_layout() -> None:
    payload = SensorSample(DeviceFlags.ARMED | DeviceFlags.SATURATED, (1.0, -2.5)).pack()
    assert payload == bytes([0x09, 2]) + np.array([1.0, -2.5], "<f4").tobytes()


def test_actuator_command_refuses_non_finite_values() -> None:
    with pytest.raises(ValueError, match="finite"):
        ActuatorCommand(0, (math.nan,))
    # ... and a decoder refuses one built by a foreign sender.
    payload = bytes([0, 0, 1]) + np.array([np.inf], "<f4").tobytes()
    with pytest.raises(PayloadError, match="non-finite"):
        ActuatorCommand.unpack(payload)


def test_oversize_payload_is_refused_by_encoder() -> None:
    big = Hello(1, 0, "r" * 200, 500.0, 0.01, (ChannelInfo("a" * 60, "b"),), ())
    assert len(big.pack()) > MAX_PAYLOAD_BYTES
    with pytest.raises(ValueError, match="maximum"):
        encode_frame(big, seq=0, timestamp_us=0)


def test_decode_errors_have_reasons() -> None:
    wire = encode_frame(Heartbeat(), seq=1, timestamp_us=1)[:-1]
    from hw_io.cobs import cobs_decode, cobs_encode

    raw = bytearray(cobs_decode(wire))
    raw[HEADER_BYTES] ^= 0x01
    with pytest.raises(CrcMismatch):
        decode_frame(cobs_encode(raw))
    short = cobs_encode(b"\x01\x02\x03")
    with pytest.raises(FrameError) as info:
        decode_frame(short)
    assert info.value.reason == "short"
    body = bytes([PROTOCOL_VERSION, 0x7E, 0, 0, 0, 0, 0, 0])
    with pytest.raises(FrameError) as info:
        decode_frame(cobs_encode(body + crc16_ccitt_false(body).to_bytes(2, "little")))
    assert info.value.reason == "type"


def test_schema_hash_is_crc32_of_listed_layouts() -> None:
    import zlib

    text = schema_text()
    assert "0x10 SensorSample: u8 flags, u8 n, n*f32 values" in text.splitlines()
    assert zlib.crc32(text.encode()) == SCHEMA_HASH


def test_sequence_gaps_and_oversize_counted() -> None:
    decoder = StreamDecoder()
    wire = b"".join(encode_frame(Heartbeat(), seq=s, timestamp_us=0) for s in (65534, 65535, 1, 4))
    assert len(decoder.feed(b"\x00" + wire)) == 4
    assert decoder.stats.seq_gaps == 1 + 2  # 0 missing across the wrap, then 2 and 3
    tail = encode_frame(Heartbeat(), seq=5, timestamp_us=0)
    out = decoder.feed(b"\x01" * (MAX_ENCODED_BYTES + 50) + b"\x00" + tail)
    stats = decoder.stats
    assert [f.seq for f in out] == [5]
    assert stats.oversize_frames == 1 and stats.resyncs == 1 and stats.seq_gaps == 3


def _corrupt(wire: bytes, rate: float, rng: np.random.Generator) -> tuple[bytes, np.ndarray]:
    buf = np.frombuffer(wire, dtype=np.uint8).copy()
    hit = rng.random(buf.size) < rate
    # XOR with a non-zero byte so every hit really changes the byte.
    buf[hit] ^= rng.integers(1, 256, size=int(hit.sum()), dtype=np.uint8)
    return buf.tobytes(), hit


def test_corruption_1e3_per_byte_never_accepts_bad_frame_and_resyncs_within_one_frame() -> None:
    rng = np.random.default_rng(20261214)
    n_frames = 20000
    sent = [
        SensorSample(DeviceFlags.ARMED, tuple(rng.normal(size=3).astype(np.float32).tolist()))
        for _ in range(n_frames)
    ]
    frames = [encode_frame(m, seq=i, timestamp_us=2000 * i) for i, m in enumerate(sent)]
    wire = b"\x00" + b"".join(frames)
    corrupted, hit = _corrupt(wire, 1e-3, rng)
    # Frame i owns bytes [start_i, end_i) with its delimiter at end_i - 1; the delimiter before
    # it is at start_i - 1.
    ends = np.cumsum([len(f) for f in frames]) + 1
    starts = ends - np.array([len(f) for f in frames])
    cum_hits = np.concatenate([[0], np.cumsum(hit)])
    intact = (cum_hits[ends] - cum_hits[starts - 1]) == 0  # own bytes and both delimiters

    decoder = StreamDecoder()
    received = []
    for lo in range(0, len(corrupted), 97):
        received += decoder.feed(corrupted[lo : lo + 97])

    seqs = [f.seq for f in received]
    assert len(set(seqs)) == len(seqs)
    for frame in received:  # nothing corrupted is ever accepted
        assert frame.message == sent[frame.seq]
        assert frame.timestamp_us == 2000 * frame.seq
    # Resynchronisation within one frame: every frame whose bytes and delimiters are intact is
    # received, however damaged its predecessor was.
    assert set(np.flatnonzero(intact).tolist()) <= set(seqs)
    n_damaged = int((~intact).sum())
    assert 100 < n_damaged < 2000  # the test really exercised corruption
    stats = decoder.stats
    assert stats.frames_ok == len(received)
    assert stats.rejected >= 1 and stats.seq_gaps == seqs[-1] - seqs[0] + 1 - len(received)


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=700), st.lists(st.integers(1, 64), max_size=10))
def test_decoder_fuzz_never_raises(garbage: bytes, chunks: list[int]) -> None:
    decoder = StreamDecoder()
    good = encode_frame(Heartbeat(), seq=9, timestamp_us=9)
    stream = garbage + b"\x00" + good
    pos = 0
    out = []
    for size in [*chunks, len(stream)]:
        out += decoder.feed(stream[pos : pos + size])
        pos += size
    # Whatever came before, a delimited good frame after it is decoded.
    assert out and out[-1].seq == 9 and out[-1].message == Heartbeat()
    assert decoder.stats.bytes_in == len(stream)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.binary(max_size=40),  # garbage, often with zeros in it
            st.just(b"\x01" * (MAX_ENCODED_BYTES + 3)),  # an oversize run
            st.integers(0, 0xFFFF).map(lambda s: encode_frame(Heartbeat(), seq=s, timestamp_us=s)),
        ),
        max_size=12,
    ),
    st.data(),
)
def test_any_chunking_equals_byte_by_byte(pieces: list[bytes], data: st.DataObject) -> None:
    """Frames and counters are the same in any chunking (whole frames inside a chunk are
    decoded in place) as one byte at a time (always through the partial-frame buffer)."""
    stream = b"".join(pieces)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    chunked, by_byte = StreamDecoder(), StreamDecoder()
    frames = [
        f
        for lo, hi in zip([0, *cuts], [*cuts, len(stream)], strict=True)
        for f in chunked.feed(stream[lo:hi])
    ]
    reference = [f for i in range(len(stream)) for f in by_byte.feed(stream[i : i + 1])]
    assert frames == reference
    assert chunked.stats == by_byte.stats


@pytest.mark.parametrize(
    ("message", "seq", "timestamp_us", "wire_hex"),
    [
        (
            Heartbeat(DeviceFlags.ARMED),
            0x1234,
            0xA1B2C3D4,
            "0c 02 40 34 12 d4 c3 b2 a1 01 27 19 00",
        ),
        (
            ActuatorCommand(7, (1.5,)),
            0,
            1000,
            "03 02 11 01 03 e8 03 01 02 07 02 01 01 05 c0 3f 35 a8 00",
        ),
        (
            SensorSample(DeviceFlags.ARMED, (0.01, 0.0, -0.25)),
            1,
            2000,
            "04 02 10 01 03 d0 07 01 07 01 03 0a d7 23 3c 01 01 01 01 01 05 80 be 8f ef 00",
        ),
        (
            Hello(
                2,
                0xC8117497,
                "p",
                500.0,
                0.006,
                (ChannelInfo("a", "rad"),),
                (ChannelInfo("u", "V", -10.0, 10.0),),
                heartbeat_interval_s=0.1,
                host_lost_timeout_s=0.5,
            ),
            0,
            0,
            "03 02 02 01 01 01 01 01 06 02 97 74 11 c8 01 05 fa 43 70 17 01 04 a0 86 01 04"
            " 20 a1 07 0f 01 70 01 01 61 03 72 61 64 01 01 75 01 56 01 03 20 c1 01 05 20 41"
            " fb 25 00",
        ),
    ],
)
def test_documented_example_frames(message, seq: int, timestamp_us: int, wire_hex: str) -> None:
    # The examples of docs/protocol.md §6, which firmware authors test against.
    wire = bytes.fromhex(wire_hex)
    assert encode_frame(message, seq=seq, timestamp_us=timestamp_us) == wire
    frame = decode_frame(wire[:-1])
    assert (frame.seq, frame.timestamp_us) == (seq, timestamp_us)
    # Decoded values are float32-rounded; re-encoding them gives the same bytes.
    assert type(frame.message) is type(message)
    assert encode_frame(frame.message, seq=seq, timestamp_us=timestamp_us) == wire


def test_documented_schema_hash() -> None:
    assert SCHEMA_HASH == 0xC8117497  # docs/protocol.md §2; a change here must bump the docs
