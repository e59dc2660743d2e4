"""Exceptions raised by :mod:`hw_io`: one base, :class:`RigLinkError`, with specific subclasses.

Every subclass carries the data needed to debug the failure as attributes, so a caller can log or
react to it without parsing the message.
"""

from __future__ import annotations

from typing import Any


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
    limit : hw_io.device_safety.SoftLimit or None
        For ``SOFT_LIMIT``: the limit ``channel`` names in the rig's soft-limit table
        (:mod:`hw_io.soft_limits`), when the host knows it; the message then says which state
        left which range.
    hint : str
        What to do about it ("" if nothing to add).
    """

    def __init__(
        self, code: str, channel: int, value: float, *, limit: Any = None, hint: str = ""
    ) -> None:
        self.code = code
        self.channel = channel
        self.value = value
        self.limit = limit
        self.hint = hint
        if limit is not None:
            from hw_io.soft_limits import describe_soft_limit  # it imports this module

            text = (
                f"device fault {code}: {describe_soft_limit(limit, value)} (soft limit {channel})"
            )
        else:
            text = f"device fault {code} (channel {channel}, value {value:g})"
        super().__init__(f"{text}; {hint}" if hint else text)


class WatchdogTooShort(RigLinkError, ValueError):
    """The loop period leaves the device's command watchdog no margin (refused before arming).

    The runner sends at most one command per period and none at a tick whose sample is late, so
    the device must tolerate ``margin_periods`` loop periods without a command.

    Attributes
    ----------
    rig : str
        The device's rig name (from its Hello).
    period_s : float
        The loop period [s].
    watchdog_timeout_s : float
        The device's command watchdog [s] (from its Hello).
    margin_periods : float
        Loop periods the watchdog must cover.
    """

    def __init__(
        self, rig: str, period_s: float, watchdog_timeout_s: float, margin_periods: float
    ) -> None:
        self.rig = rig
        self.period_s = period_s
        self.watchdog_timeout_s = watchdog_timeout_s
        self.margin_periods = margin_periods
        min_rate_hz = margin_periods / watchdog_timeout_s
        super().__init__(
            f"loop period {period_s * 1e3:g} ms ({1.0 / period_s:g} Hz) is too long for the "
            f"device's command watchdog of {watchdog_timeout_s * 1e3:g} ms (rig {rig!r}): the "
            f"watchdog must cover {margin_periods:g} loop periods (a tick whose sample is late "
            f"sends no command), so the loop must run at >= {min_rate_hz:g} Hz. Run faster "
            "(RunOptions.rate_hz and the controller's sample_time; frictionlab run --rate-hz) or "
            "give the device a longer watchdog (emulator: EmulatorConfig.watchdog_periods; "
            "frictionlab emulate --watchdog-periods). Nothing was armed."
        )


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
