"""A meshcat server we own by pid, and a client window with timeouts.

meshcat-python's own ``Visualizer()`` starts ``meshcat.servers.zmqserver`` as a subprocess,
prints its URL, talks to it over a ZeroMQ REQ socket that waits forever for each answer, and
only stops the server at interpreter exit. Here:

- :class:`MeshcatServer` starts the same server module, reads its two URL lines within a
  timeout, drains its output so it never blocks on a full pipe, and stops it by its pid
  (terminate, then kill after a grace period) in :meth:`MeshcatServer.stop` or on leaving a
  ``with`` block.
- :class:`ZmqWindow` is the client side of meshcat's window interface with a timeout on every
  request (:class:`~viz.errors.MeshcatTimeout`), rebuilding its socket after a timeout as a REQ
  socket must. meshcat's ``wait()`` (block until a browser connects) is not offered: it can hang
  with current pyzmq/tornado, and nothing here needs it.

Examples
--------
Live scene in a browser tab or a Jupyter cell::

    from viz.server import MeshcatServer
    from viz.scenes import build_scene, draw_state

    with MeshcatServer() as server:
        vis = server.visualizer()
        print(server.web_url)          # open in a browser, or in Jupyter: vis.jupyter_cell()
        scene = build_scene(vis, "pendulum")
        draw_state(vis, scene, [0.1, 0.0, 0.0, 0.0])
"""

from __future__ import annotations

import atexit
import collections
import logging
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from viz._validation import check_positive
from viz.errors import MeshcatServerError, MeshcatTimeout

logger = logging.getLogger(__name__)


class ZmqWindow:
    """meshcat window interface over ZeroMQ with a timeout on every request.

    Parameters
    ----------
    zmq_url : str
        The server's ZeroMQ address, e.g. ``"tcp://127.0.0.1:6000"``.
    timeout_s : float
        Longest wait for each answer [s].
    web_url : str, optional
        The viewer's address; asked from the server when omitted.

    Notes
    -----
    Not thread-safe: one window per thread (the live view's worker has its own).
    """

    def __init__(self, zmq_url: str, *, timeout_s: float = 5.0, web_url: str | None = None):
        import zmq

        self._zmq = zmq
        self.zmq_url = zmq_url
        self.timeout_s = check_positive("timeout_s", timeout_s)
        self._context: Any = zmq.Context.instance()
        self._socket: Any = None
        self._connect()
        self.web_url = web_url if web_url is not None else self._request([b"url"]).decode()

    def _connect(self) -> None:
        if self._socket is not None:
            self._socket.close(linger=0)
        self._socket = self._context.socket(self._zmq.REQ)
        self._socket.setsockopt(self._zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

    def _request(self, frames: list[bytes]) -> bytes:
        name = frames[0].decode(errors="replace")
        timeout_ms = int(1000 * self.timeout_s)
        if not self._socket.poll(timeout_ms, self._zmq.POLLOUT):
            self._connect()
            raise MeshcatTimeout(name, self.timeout_s)
        self._socket.send_multipart(frames)
        if not self._socket.poll(timeout_ms, self._zmq.POLLIN):
            # A REQ socket that sent without receiving is stuck; start over with a new one.
            self._connect()
            raise MeshcatTimeout(name, self.timeout_s)
        reply: bytes = self._socket.recv()
        return reply

    def send(self, command: Any) -> None:
        """Send one meshcat command and wait (up to ``timeout_s``) for the server's ``ok``.

        Raises
        ------
        MeshcatTimeout
            If the server does not answer in time.
        MeshcatServerError
            If the server answers with an error.
        """
        import umsgpack

        data = command.lower()
        reply = self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
        if reply != b"ok":
            raise MeshcatServerError(f"meshcat server refused {data['type']!r}: {reply[:200]!r}")

    def get_scene(self) -> str:
        """Return the server's static HTML of the current scene."""
        return self._request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        """Close the socket (the server keeps running)."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None


def _drain(stream: IO[bytes], lines: collections.deque[str], ready: threading.Event) -> None:
    for raw in iter(stream.readline, b""):
        lines.append(raw.decode("utf-8", errors="replace").strip())
        if lines and lines[-1].startswith("web_url="):
            ready.set()
    ready.set()


class MeshcatServer:
    """A ``meshcat.servers.zmqserver`` subprocess, started and stopped by pid.

    Parameters
    ----------
    start_timeout_s : float
        Longest wait for the server to print its URLs [s].
    stop_timeout_s : float
        Grace period between terminate and kill when stopping [s].
    request_timeout_s : float
        Timeout of each request of the windows made by :meth:`window` [s].

    Attributes
    ----------
    pid : int or None
        The server's process id while it runs.
    zmq_url, web_url : str
        Its ZeroMQ and browser addresses (empty before :meth:`start`).
    """

    def __init__(
        self,
        *,
        start_timeout_s: float = 20.0,
        stop_timeout_s: float = 3.0,
        request_timeout_s: float = 5.0,
    ) -> None:
        self.start_timeout_s = check_positive("start_timeout_s", start_timeout_s)
        self.stop_timeout_s = check_positive("stop_timeout_s", stop_timeout_s)
        self.request_timeout_s = check_positive("request_timeout_s", request_timeout_s)
        self._proc: subprocess.Popen[bytes] | None = None
        self._stderr: IO[bytes] | None = None
        self._lines: collections.deque[str] = collections.deque(maxlen=200)
        self.zmq_url = ""
        self.web_url = ""

    @property
    def pid(self) -> int | None:
        """Process id of the running server, or ``None``."""
        return self._proc.pid if self._proc is not None else None

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.flush()
        return Path(self._stderr.name).read_text(errors="replace")[-2000:]

    def start(self) -> MeshcatServer:
        """Start the server and wait for its URLs.

        Raises
        ------
        MeshcatServerError
            If it exits or stays silent for ``start_timeout_s``; it is stopped first.
        """
        if self._proc is not None:
            return self
        self._stderr = tempfile.NamedTemporaryFile(prefix="meshcat-server-", suffix=".log")
        cmd = [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"]
        self._proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        ready = threading.Event()
        assert self._proc.stdout is not None
        threading.Thread(
            target=_drain,
            args=(self._proc.stdout, self._lines, ready),
            daemon=True,
            name=f"meshcat-server-{self._proc.pid}-stdout",
        ).start()
        deadline = time.monotonic() + self.start_timeout_s
        while not ready.wait(0.05):
            if time.monotonic() > deadline or self._proc.poll() is not None:
                break
        urls = {k: v for k, _, v in (ln.partition("=") for ln in self._lines) if v}
        if "zmq_url" not in urls or "web_url" not in urls:
            pid, tail = self._proc.pid, self._stderr_tail()
            self.stop()
            raise MeshcatServerError(
                f"meshcat server gave no URLs within {self.start_timeout_s:g} s",
                pid=pid,
                stderr=tail,
            )
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        # The server runs in its own session, so it would outlive us; stop it at exit too.
        atexit.register(self.stop)
        logger.info("meshcat server pid %d at %s (viewer %s)", self.pid, self.zmq_url, self.web_url)
        return self

    def window(self, *, timeout_s: float | None = None) -> ZmqWindow:
        """A new client window on this server (one per thread)."""
        if self._proc is None:
            raise MeshcatServerError("meshcat server is not running; call start() first")
        return ZmqWindow(
            self.zmq_url, timeout_s=timeout_s or self.request_timeout_s, web_url=self.web_url
        )

    def visualizer(self, *, timeout_s: float | None = None) -> Any:
        """A ``meshcat.Visualizer`` on a new :meth:`window`."""
        import meshcat

        return meshcat.Visualizer(window=self.window(timeout_s=timeout_s))

    def stop(self) -> None:
        """Stop the server by its pid: terminate, wait ``stop_timeout_s``, then kill."""
        proc, self._proc = self._proc, None
        atexit.unregister(self.stop)
        if proc is not None:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(self.stop_timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(self.stop_timeout_s)
            logger.info("meshcat server pid %d stopped (exit %s)", proc.pid, proc.returncode)
            if proc.stdout is not None:
                proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
