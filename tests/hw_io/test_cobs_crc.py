"""COBS and CRC-16 known vectors and properties."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hw_io.cobs import cobs_decode, cobs_encode, cobs_max_encoded_length
from hw_io.crc import crc16_ccitt_false
from hw_io.errors import CobsDecodeError

# Examples from the Wikipedia page "Consistent Overhead Byte Stuffing" (section "Encoding
# examples"), which follow Cheshire & Baker (1999).
_WIKIPEDIA_VECTORS = [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
    (bytes(range(0, 255)), b"\x01\xff" + bytes(range(1, 255))),
    (bytes(range(1, 256)), b"\xff" + bytes(range(1, 255)) + b"\x02\xff"),
    (bytes(range(2, 256)) + b"\x00", b"\xff" + bytes(range(2, 256)) + b"\x01\x01"),
    (bytes(range(3, 256)) + b"\x00\x01", b"\xfe" + bytes(range(3, 256)) + b"\x02\x01"),
]


@pytest.mark.parametrize(("raw", "encoded"), _WIKIPEDIA_VECTORS)
def test_cobs_known_vectors(raw: bytes, encoded: bytes) -> None:
    assert cobs_encode(raw) == encoded
    assert cobs_decode(encoded) == raw


def test_cobs_decoder_accepts_trailing_block_after_full_block() -> None:
    # Cheshire & Baker's original encoder appends 0x01 after a final 0xFF block.
    assert cobs_decode(b"\xff" + bytes(range(1, 255)) + b"\x01") == bytes(range(1, 255))


@given(st.binary(max_size=1200))
def test_cobs_round_trip_has_no_zero_and_bounded_overhead(data: bytes) -> None:
    encoded = cobs_encode(data)
    assert 0 not in encoded
    assert len(encoded) <= cobs_max_encoded_length(len(data))
    assert cobs_decode(encoded) == data


@pytest.mark.parametrize(
    ("encoded", "position"),
    [(b"", 0), (b"\x03\x11", 0), (b"\x02\x00", 1), (b"\x02\x11\x05\x01", 2)],
)
def test_cobs_rejects_invalid_input_with_position(encoded: bytes, position: int) -> None:
    with pytest.raises(CobsDecodeError) as info:
        cobs_decode(encoded)
    assert info.value.position == position


def _cobs_decode_by_blocks(encoded: bytes) -> bytes | None:
    """Reference decoder, block by block from the definition; None where input is invalid."""
    out, i = bytearray(), 0
    while i < len(encoded):
        code = encoded[i]
        if code == 0 or i + code > len(encoded) or 0 in encoded[i + 1 : i + code]:
            return None
        out += encoded[i + 1 : i + code]
        i += code
        if code != 0xFF and i < len(encoded):
            out.append(0)
    return bytes(out) if encoded else None


@given(st.binary(max_size=600))
def test_cobs_decode_agrees_with_the_block_definition_on_any_bytes(encoded: bytes) -> None:
    expected = _cobs_decode_by_blocks(encoded)
    if expected is None:
        with pytest.raises(CobsDecodeError):
            cobs_decode(encoded)
    else:
        assert cobs_decode(encoded) == expected


@given(st.lists(st.binary(min_size=1, max_size=300).map(lambda b: cobs_encode(b)), max_size=3))
def test_cobs_decode_agrees_on_concatenated_valid_frames(parts: list[bytes]) -> None:
    encoded = b"".join(parts)  # valid block structure, often with full 0xFF blocks inside
    expected = _cobs_decode_by_blocks(encoded)
    if expected is None:
        with pytest.raises(CobsDecodeError):
            cobs_decode(encoded)
    else:
        assert cobs_decode(encoded) == expected


def _crc16_bitwise(data: bytes) -> int:
    """Reference CRC-16/CCITT-FALSE, bit by bit from its definition (poly 0x1021, init 0xFFFF)."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc16_check_value() -> None:
    # The catalogued check value of CRC-16/CCITT-FALSE (reveng CRC catalogue, "CRC-16/IBM-3740").
    assert crc16_ccitt_false(b"123456789") == 0x29B1
    assert crc16_ccitt_false(b"") == 0xFFFF


@given(st.binary(max_size=300), st.integers(0, 300))
def test_crc16_matches_bitwise_definition_and_chains(data: bytes, split: int) -> None:
    assert crc16_ccitt_false(data) == _crc16_bitwise(data)
    head, tail = data[:split], data[split:]
    assert crc16_ccitt_false(tail, crc16_ccitt_false(head)) == crc16_ccitt_false(data)
