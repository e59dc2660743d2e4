"""The device end of a pseudo-terminal, for the rig emulator.

:class:`PtyEndpoint` creates a pty pair with :func:`os.openpty`, puts it in raw mode (no echo,
no line editing, no CR/LF translation: bytes pass untouched) and serves the *master* side; a host
opens the *slave* path (:attr:`PtyEndpoint.slave_path`, e.g. ``/dev/pts/7``) like a serial port.
The endpoint keeps its own slave descriptor open so the master does not report EIO while no host
is connected, and writes never block: when nobody reads and the pty buffer is full, frames are
dropped and counted, as a UART with nobody listening would lose them.

The endpoint never waits in the kernel's tty layer: bytes the host writes reach the master's
line discipline through a kernel worker thread (the tty "flip buffer" work), and ``select`` or
``read`` on an empty input first *waits for that worker* (``tty_buffer_flush_work``). The worker
runs at normal priority, so on a loaded machine an emulator at ``SCHED_FIFO`` would sit there
for milliseconds and miss its sample instants. :meth:`PtyEndpoint.read_available` reads only
what ``FIONREAD`` says is there, and :meth:`PtyEndpoint.wait_readable` sleeps in short slices
(:data:`POLL_SLICE_S`) between ``FIONREAD`` checks instead of calling ``select``. Where the
emulator must know that nothing is still on its way — before it declares a watchdog trip or a
lost host — :meth:`PtyEndpoint.settle_input` waits for that worker on purpose.
"""

from __future__ import annotations

import errno
import fcntl
import logging
import os
import select
import struct
import termios
import time
import tty

from hw_io.errors import LinkClosed

_log = logging.getLogger(__name__)

#: Sleep slice of :meth:`PtyEndpoint.wait_readable` between checks for input [s]: the latency
#: it adds to a received byte, for 1e4 wake-ups per second while waiting.
POLL_SLICE_S = 1e-4

_INT = struct.Struct("i")


class PtyEndpoint:
    """Master side of a fresh raw-mode pseudo-terminal.

    Attributes
    ----------
    slave_path : str
        Path the host opens (e.g. with :class:`hw_io.transport.SerialLink`).
    url : str
        Same as ``slave_path`` (for logs).
    dropped_writes : int
        Writes dropped because the pty buffer was full (nobody reading).
    """

    def __init__(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave, termios.TCSANOW)
        attrs = termios.tcgetattr(slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(slave, termios.TCSANOW, attrs)
        os.set_blocking(master, False)
        self._master = master
        self._slave = slave
        self.slave_path = os.ttyname(slave)
        self.url = self.slave_path
        self.dropped_writes = 0
        _log.info("pseudo-terminal ready at %s", self.slave_path)

    def fileno(self) -> int:
        """The master file descriptor."""
        return self._master

    def pending(self) -> int:
        """Bytes the host sent that can be read now (``FIONREAD``; never waits)."""
        try:
            return int(_INT.unpack(fcntl.ioctl(self._master, termios.FIONREAD, b"\0" * 4))[0])
        except OSError as exc:
            if exc.errno == errno.EIO:
                return 0
            raise LinkClosed(self.url, str(exc)) from exc

    def read_available(self) -> bytes:
        """Return the bytes the host sent so far, without blocking."""
        if not self.pending():
            return b""
        chunks = []
        while True:
            try:
                chunk = os.read(self._master, 4096)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno == errno.EIO:  # no slave open anywhere: nothing to read
                    break
                raise LinkClosed(self.url, str(exc)) from exc
            if not chunk:
                break
            chunks.append(chunk)
            if len(chunk) < 4096:
                break
        return b"".join(chunks)

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] for bytes from the host (slices of ``POLL_SLICE_S``)."""
        end = time.monotonic() + max(timeout_s, 0.0)
        while True:
            if self.pending():
                return True
            left = end - time.monotonic()
            if left <= 0.0:
                return False
            time.sleep(min(left, POLL_SLICE_S))

    def settle_input(self) -> None:
        """Wait until bytes the host already wrote have reached this end.

        A zero-timeout ``select`` waits for the tty layer's worker to hand over what is in
        flight (however late a loaded machine runs it), the way firmware reads its UART's
        receive FIFO before a timeout check.
        """
        select.select([self._master], [], [], 0.0)

    def write(self, data: bytes) -> None:
        """Send ``data`` to the host; dropped (and counted) if the pty buffer is full."""
        try:
            written = os.write(self._master, data)
        except BlockingIOError:
            self.dropped_writes += 1
            return
        except OSError as exc:
            raise LinkClosed(self.url, str(exc)) from exc
        if written < len(data):
            # A partial frame would corrupt the next one; finish it with a delimiter instead.
            self.dropped_writes += 1
            try:
                os.write(self._master, b"\x00")
            except BlockingIOError:
                pass

    def close(self) -> None:
        """Close both descriptors; idempotent."""
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = -1

    def __enter__(self) -> PtyEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
