"""Exceptions raised by :mod:`hw_io`: one base, :class:`RigLinkError`, with specific subclasses.

Every subclass carries the data needed to debug the failure as attributes, so a caller can log or
react to it without parsing the message.
"""

from __future__ import annotations


class RigLinkError(Exception):
    """Base class of every error raised by :mod:`hw_io`."""


class FrameError(RigLinkError):
    """A received frame could not be decoded (bad COBS, CRC, length or message type).

    Attributes
    ----------
    reason : str
        Short machine-readable reason (``"cobs"``, ``"crc"``, ``"short"``, ``"oversize"``,
        ``"version"``, ``"type"``, ``"payload"``).
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(message)


class CobsDecodeError(FrameError):
    """The bytes between two delimiters are not valid COBS.

    Attributes
    ----------
    position : int
        Byte offset in the encoded frame where decoding failed.
    """

    def __init__(self, message: str, position: int) -> None:
        self.position = position
        super().__init__("cobs", f"{message} at byte {position}")


class CrcMismatch(FrameError):
    """The CRC carried by a frame does not match the CRC of its header and payload.

    Attributes
    ----------
    received, computed : int
        The CRC-16 in the frame and the one computed over its contents.
    """

    def __init__(self, received: int, computed: int) -> None:
        self.received = received
        self.computed = computed
        super().__init__(
            "crc", f"CRC mismatch: frame has 0x{received:04X}, computed 0x{computed:04X}"
        )


class PayloadError(FrameError):
    """A payload does not match the fixed layout of its message type.

    Attributes
    ----------
    message_type : int
        The type byte of the frame.
    """

    def __init__(self, message_type: int, message: str) -> None:
        self.message_type = message_type
        super().__init__("payload", message)


class LinkTimeout(RigLinkError):
    """Nothing (or not the expected message) arrived within the allowed time.

    Attributes
    ----------
    waiting_for : str
        What was awaited (e.g. ``"Hello"``).
    timeout_s : float
        How long it was awaited [s].
    """

    def __init__(self, waiting_for: str, timeout_s: float) -> None:
        self.waiting_for = waiting_for
        self.timeout_s = timeout_s
        super().__init__(f"no {waiting_for} from the rig within {timeout_s:g} s")


class HandshakeMismatch(RigLinkError):
    """The device's handshake disagrees with what the host expects.

    Attributes
    ----------
    field : str
        Which handshake field disagrees (``"protocol_version"``, ``"schema_hash"``, ``"rig"``,
        ``"n_sensors"``, ...).
    expected, received : object
        The host's value and the device's value.
    """

    def __init__(self, field: str, expected: object, received: object) -> None:
        self.field = field
        self.expected = expected
        self.received = received
        super().__init__(
            f"handshake mismatch in {field}: host expects {expected!r}, device sent {received!r}"
        )


class DeviceFault(RigLinkError):
    """The device reported a fault (or refused to arm).

    Attributes
    ----------
    code : str
        The :class:`hw_io.messages.FaultCode` name (``"SOFT_LIMIT"``, ``"WATCHDOG"``, ...).
    channel : int
        Index of the limit or channel involved (255 if none).
    value : float
        The offending value in SI units (NaN if none).
    """

    def __init__(self, code: str, channel: int, value: float) -> None:
        self.code = code
        self.channel = channel
        self.value = value
        super().__init__(f"device fault {code} (channel {channel}, value {value:g})")


class LinkClosed(RigLinkError):
    """The transport was closed or disconnected while in use.

    Attributes
    ----------
    url : str
        The link's URL or device path.
    """

    def __init__(self, url: str, detail: str = "") -> None:
        self.url = url
        super().__init__(f"link {url!r} closed" + (f": {detail}" if detail else ""))


class EmulatorError(RigLinkError):
    """The rig emulator could not start or stopped abnormally.

    Attributes
    ----------
    rig : str
        The emulated rig's name.
    """

    def __init__(self, rig: str, message: str) -> None:
        self.rig = rig
        super().__init__(f"emulator for {rig!r}: {message}")


class RunLogError(RigLinkError):
    """A run log file is missing, not a run log, or has an unreadable header.

    Attributes
    ----------
    path : str
        The file.
    """

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"run log {path}: {message}")
