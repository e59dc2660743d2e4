"""Consistent Overhead Byte Stuffing (COBS), the framing of the rig protocol.

COBS (Cheshire & Baker, "Consistent Overhead Byte Stuffing", IEEE/ACM Trans. Networking 7(2),
1999) rewrites a byte string so that it contains no ``0x00``; a ``0x00`` then marks the end of
each frame on the wire, and a receiver that starts in the middle of a frame resynchronises at the
next ``0x00``. The encoded data is a sequence of blocks ``code, b_1 … b_{code-1}``: each block
stands for its ``code − 1`` non-zero bytes followed by a zero, except that a block with
``code == 0xFF`` (254 data bytes) has no zero after it and the zero after the last block is
implicit. Overhead is at most ``ceil(n / 254)`` bytes for ``n`` input bytes (at least 1).

This module implements the variant that omits a trailing ``0x01`` block after a final full
``0xFF`` block (as in the examples on Wikipedia's "Consistent Overhead Byte Stuffing" page); the
decoder accepts both forms.
"""

from __future__ import annotations

from hw_io.errors import CobsDecodeError

#: Largest number of data bytes in one COBS block.
_BLOCK = 254

#: The code byte of a block of ``k`` data bytes, ``k`` = 0 … 253.
_CODES = tuple(bytes((k + 1,)) for k in range(_BLOCK))


def cobs_max_encoded_length(n: int) -> int:
    """Return the longest COBS encoding of ``n`` bytes (without the delimiter).

    Examples
    --------
    >>> cobs_max_encoded_length(0), cobs_max_encoded_length(254), cobs_max_encoded_length(255)
    (1, 255, 257)
    """
    if n < 0:
        raise ValueError(f"n must be >= 0; got {n}")
    return n + max(1, -(-n // _BLOCK))


def cobs_encode(data: bytes | bytearray | memoryview) -> bytes:
    """Encode ``data`` with COBS; the result contains no ``0x00`` byte.

    Parameters
    ----------
    data : bytes-like
        Any bytes, zeros included.

    Returns
    -------
    bytes
        The encoded block sequence, without the trailing ``0x00`` delimiter.

    Examples
    --------
    >>> cobs_encode(b"\\x11\\x22\\x00\\x33").hex(" ")
    '03 11 22 02 33'
    """
    src = bytes(data)
    n = len(src)
    if n < _BLOCK:
        # No block can be full: each run of non-zero bytes (split at the zeros, the last one
        # ended by the implicit zero) becomes its length + 1 followed by the run.
        return b"".join([_CODES[len(run)] + run for run in src.split(b"\x00")])
    out = bytearray()
    start = 0
    while True:
        stop = min(start + _BLOCK, n)
        zero = src.find(0, start, stop)
        if zero != -1:
            out.append(zero - start + 1)
            out += src[start:zero]
            start = zero + 1
            continue
        length = stop - start
        if length == _BLOCK:
            out.append(0xFF)
            out += src[start:stop]
            start = stop
            if start == n:
                break
            continue
        out.append(length + 1)
        out += src[start:stop]
        break
    return bytes(out)


def cobs_decode(encoded: bytes | bytearray | memoryview) -> bytes:
    """Decode one COBS-encoded frame (without its ``0x00`` delimiter).

    Parameters
    ----------
    encoded : bytes-like
        The bytes received between two delimiters.

    Returns
    -------
    bytes
        The original data.

    Raises
    ------
    CobsDecodeError
        If ``encoded`` is empty, contains a ``0x00`` or a block runs past its end.

    Examples
    --------
    >>> cobs_decode(bytes.fromhex("03 11 22 02 33")).hex(" ")
    '11 22 00 33'
    """
    src = bytes(encoded)
    n = len(src)
    if n == 0:
        raise CobsDecodeError("empty frame", 0)
    if 0 in src:
        raise CobsDecodeError("zero byte inside a COBS frame", src.index(0))
    # Every block but a full one stands for its data and a zero: the decoded frame is the
    # encoded one shifted by one byte, each later block's code byte replaced by that zero.
    out = bytearray(src)
    start = 0
    while True:
        code = src[start]
        if code == 0xFF:
            return _decode_with_full_blocks(src)
        end = start + code
        if end >= n:
            break
        out[end] = 0
        start = end
    if end > n:
        raise CobsDecodeError(f"block of length {code} runs past the frame end ({n})", start)
    return bytes(out[1:])


def _decode_with_full_blocks(src: bytes) -> bytes:
    """Block-by-block decoding, for frames with a full (``0xFF``) block (no zero after it)."""
    n = len(src)
    out = bytearray()
    i = 0
    while i < n:
        code = src[i]
        end = i + code
        if end > n:
            raise CobsDecodeError(f"block of length {code} runs past the frame end ({n})", i)
        out += src[i + 1 : end]
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
