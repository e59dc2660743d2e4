"""Byte transports of the rig link: anything :func:`serial.serial_for_url` opens.

A real port (``/dev/ttyUSB0``, ``/dev/ttyACM0``), a pseudo-terminal path (``/dev/pts/7``, as
printed by ``frictionlab emulate``), ``socket://host:port`` or ``loop://`` all go through
:class:`SerialLink`. pyserial is imported when a link is opened, not at package import.

Reads never block: :meth:`SerialLink.read_available` returns what has arrived, and
:meth:`SerialLink.wait_readable` waits (``select`` on the file descriptor where there is one)
with an explicit timeout in seconds.
"""

from __future__ import annotations

import logging
import os
import select
import time
import warnings
from pathlib import Path
from typing import Any, Protocol

from hw_io.errors import LinkClosed, LinkTimeout

_log = logging.getLogger(__name__)

#: Where Linux exposes USB-serial adapters (FTDI, CP210x, ...).
USB_SERIAL_SYSFS = Path("/sys/bus/usb-serial/devices")

#: Largest read of one :meth:`SerialLink.read_available` call [bytes] (> 15 frames).
_READ_CHUNK = 4096

#: Above this latency timer [ms] an FTDI-style adapter batches bytes and adds that much delay.
LATENCY_TIMER_WARN_MS = 1


class ByteChannel(Protocol):
    """The small interface the protocol layer needs from a transport."""

    url: str

    def read_available(self) -> bytes:
        """Return the bytes received so far (possibly none), without blocking."""
        ...

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` seconds for bytes; return whether some arrived."""
        ...

    def write(self, data: bytes) -> None:
        """Send ``data``."""
        ...

    def close(self) -> None:
        """Release the transport; idempotent."""
        ...


def usb_latency_timer_ms(port: str, *, sysfs_root: Path = USB_SERIAL_SYSFS) -> int | None:
    """Return the latency timer [ms] of the USB-serial adapter behind ``port``, if it has one.

    Parameters
    ----------
    port : str
        Device path (symlinks such as ``/dev/serial/by-id/...`` are resolved).
    sysfs_root : Path
        The sysfs directory holding ``<tty>/latency_timer``.

    Returns
    -------
    int or None
        The timer, or ``None`` if ``port`` is not a USB-serial adapter (pty, ACM, socket).
    """
    if "://" in port:
        return None
    tty = os.path.basename(os.path.realpath(port))
    path = sysfs_root / tty / "latency_timer"
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def warn_if_high_latency_timer(port: str, *, sysfs_root: Path = USB_SERIAL_SYSFS) -> int | None:
    """Warn (``RuntimeWarning`` and a log line) if ``port``'s USB latency timer is above 1 ms.

    Returns the timer value (``None`` if there is none). FTDI adapters default to 16 ms, which
    holds received bytes back for up to 16 ms: fatal for a 500 Hz loop. Fix with
    ``echo 1 > /sys/bus/usb-serial/devices/<tty>/latency_timer`` (or a udev rule).
    """
    value = usb_latency_timer_ms(port, sysfs_root=sysfs_root)
    if value is not None and value > LATENCY_TIMER_WARN_MS:
        tty = os.path.basename(os.path.realpath(port))
        message = (
            f"USB-serial latency timer of {port} is {value} ms: received bytes may be held back "
            f"that long; set it to 1 with 'echo 1 > {sysfs_root / tty / 'latency_timer'}'"
        )
        _log.warning("%s", message)
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return value


class SerialLink:
    """A rig link opened with :func:`serial.serial_for_url`, in raw mode, non-blocking reads.

    Parameters
    ----------
    url : str
        Port path or pyserial URL (``socket://``, ``loop://``, ...).
    baudrate : int
        Line rate [bit/s]; ignored by ptys, sockets and USB-CDC devices.
    write_timeout_s : float
        A write blocked longer than this raises :class:`hw_io.errors.LinkTimeout` [s].
    exclusive : bool
        Lock the port (POSIX ``flock``) so no second program can open it; only for device paths.

    Examples
    --------
    >>> with SerialLink("loop://") as link:
    ...     link.write(b"abc")
    ...     link.wait_readable(0.1), link.read_available()
    (True, b'abc')
    """

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = 1_000_000,
        write_timeout_s: float = 0.5,
        exclusive: bool = False,
    ) -> None:
        if not isinstance(url, str) or not url:
            raise ValueError(f"url must be a port path or pyserial URL; got {url!r}")
        if not write_timeout_s > 0:
            raise ValueError(f"write_timeout_s must be > 0; got {write_timeout_s!r}")
        import serial  # pyserial is optional at package import

        self.url = url
        self._serial_module = serial
        kwargs: dict[str, Any] = {
            "baudrate": baudrate,
            "timeout": 0,
            "write_timeout": write_timeout_s,
        }
        if exclusive and "://" not in url:
            kwargs["exclusive"] = True
        try:
            self._port = serial.serial_for_url(url, **kwargs)
        except (serial.SerialException, ValueError) as exc:
            raise LinkClosed(url, f"cannot open: {exc}") from exc
        self._write_timeout_s = write_timeout_s
        try:
            self._fd: int | None = self._port.fileno()
        except (AttributeError, NotImplementedError, OSError, serial.SerialException):
            self._fd = None
        # A device path (tty, pty) is read straight from its descriptor.
        self._tty_fd = self._fd if "://" not in url and self._fd is not None else None
        if "://" not in url:
            warn_if_high_latency_timer(url)
        self._port.reset_input_buffer()
        _log.info("opened rig link %s (fd %s)", url, self._fd)

    @property
    def is_open(self) -> bool:
        """Whether the port is open."""
        return bool(self._port.is_open)

    def read_available(self) -> bytes:
        """Return the bytes received so far, without blocking.

        Raises
        ------
        LinkClosed
            If the port was closed or the device disconnected.
        """
        try:
            n = self._port.in_waiting
            if not n:
                return b""
            if self._tty_fd is not None:
                # One read(2) on the non-blocking descriptor (pyserial's read() adds two
                # select(2) calls); in_waiting above raises if the device went away.
                try:
                    return os.read(self._tty_fd, max(n, _READ_CHUNK))
                except BlockingIOError:
                    return b""
            # Socket-like URLs report 1 for "some bytes" (pyserial's socket://): ask for a whole
            # chunk; with timeout 0 the read returns what has arrived.
            return bytes(self._port.read(max(n, _READ_CHUNK)))
        except (self._serial_module.SerialException, OSError) as exc:
            raise LinkClosed(self.url, str(exc)) from exc

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] for received bytes; return whether there are some."""
        if timeout_s < 0:
            timeout_s = 0.0
        if self._fd is not None:
            try:
                ready, _, _ = select.select([self._fd], [], [], timeout_s)
            except (OSError, ValueError) as exc:
                raise LinkClosed(self.url, str(exc)) from exc
            return bool(ready)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if self._port.in_waiting:
                    return True
            except (self._serial_module.SerialException, OSError) as exc:
                raise LinkClosed(self.url, str(exc)) from exc
            if time.monotonic() >= deadline:
                return False
            time.sleep(2e-4)

    def write(self, data: bytes) -> None:
        """Send ``data``.

        On descriptor-backed ports the bytes go straight to the (non-blocking) descriptor and
        the call waits for writability only if the kernel buffer is full, so a normal write costs
        one system call.

        Raises
        ------
        LinkTimeout
            If the write blocks longer than ``write_timeout_s``.
        LinkClosed
            If the port was closed or the device disconnected.
        """
        if self._fd is None:
            try:
                self._port.write(data)
            except self._serial_module.SerialTimeoutException as exc:
                raise LinkTimeout("write completion", self._write_timeout_s) from exc
            except (self._serial_module.SerialException, OSError) as exc:
                raise LinkClosed(self.url, str(exc)) from exc
            return
        view = memoryview(data)
        deadline = time.monotonic() + self._write_timeout_s
        while view:
            try:
                view = view[os.write(self._fd, view) :]
                continue
            except BlockingIOError:
                pass
            except OSError as exc:
                raise LinkClosed(self.url, f"write failed: {exc}") from exc
            left_s = deadline - time.monotonic()
            if left_s <= 0 or not select.select([], [self._fd], [], left_s)[1]:
                raise LinkTimeout("write completion", self._write_timeout_s)

    def close(self) -> None:
        """Close the port; idempotent."""
        if self._port.is_open:
            self._port.close()
            _log.info("closed rig link %s", self.url)

    def __enter__(self) -> SerialLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
