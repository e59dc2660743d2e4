"""CRC-16/CCITT-FALSE, the frame check of the rig protocol.

Parameters of the CRC (Williams' model, as catalogued by Greg Cook's "reveng" CRC catalogue):
width 16, polynomial 0x1021 (x¹⁶ + x¹² + x⁵ + 1), initial value 0xFFFF, no input or output
reflection, final XOR 0x0000. Check value: ``crc16_ccitt_false(b"123456789") == 0x29B1``.

The computation is done by :func:`binascii.crc_hqx`, which implements exactly this
(non-reflected, MSB-first) CRC with a caller-chosen initial value.
"""

from __future__ import annotations

import binascii

#: CRC-16/CCITT-FALSE initial register value.
CRC16_INIT = 0xFFFF

#: CRC-16/CCITT-FALSE generator polynomial (implicit x¹⁶ term omitted).
CRC16_POLY = 0x1021


def crc16_ccitt_false(data: bytes | bytearray | memoryview, crc: int = CRC16_INIT) -> int:
    """Return the CRC-16/CCITT-FALSE of ``data``.

    Parameters
    ----------
    data : bytes-like
        The bytes to check.
    crc : int, optional
        Register value to continue from (``0xFFFF`` for a fresh CRC); passing the CRC of a prefix
        continues the computation over ``data``.

    Returns
    -------
    int
        The 16-bit CRC, ``0 <= crc <= 0xFFFF``.

    Examples
    --------
    >>> hex(crc16_ccitt_false(b"123456789"))
    '0x29b1'
    """
    return binascii.crc_hqx(data, crc)
