"""Live meshcat view fed from a simulation or a rig run, never blocking the control loop.

The producer (a simulator callback, the rig runner's sample hook) calls
:meth:`LiveView.push` with each new state; that appends to a bounded deque (the oldest frame
falls out when it is full) and returns at once. A worker thread draws the newest frame at the
display rate (at most 60 Hz) through its own meshcat window whose every request has a timeout,
so a slow or vanished browser/server costs the producer nothing. The worker is a thread, not a
process: its work is ZeroMQ I/O (which releases the GIL) and a few 4×4 products per frame, and
the meshcat server is already a process of its own.

Examples
--------
Watch a stepped simulation (or, identically, the states a rig run reports)::

    import plants
    from viz.live import LiveView

    rig = plants.get_rig("pendulum")
    sim = plants.RigSimulation(rig, x0=[0.05, 0.0, 0.0, 0.0])
    with LiveView("pendulum") as view:       # starts a meshcat server, stopped (by pid) on exit
        print(view.web_url)                  # open it in a browser tab
        for _ in range(2000):
            sim.advance([0.0], 0.005)
            view.push(sim.t, sim.x)          # returns at once, whatever the browser does
    print(view.stats())

In Jupyter, make ``view.jupyter_cell()`` the last line of a cell to embed the live viewer; a
recorded run plays with ``view.play(traj.t, traj.x)``.
"""

from __future__ import annotations

import collections
import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from viz._validation import check_positive
from viz.errors import BadArgument, StateShapeError
from viz.geometry import RigGeometry, geometry_for
from viz.poses import STATE_SIZES

logger = logging.getLogger(__name__)

#: Highest display rate accepted [Hz]; browsers draw at 60 Hz.
MAX_DISPLAY_RATE_HZ = 60.0


class LiveViewStatus(enum.Enum):
    """State of a :class:`LiveView`."""

    NOT_STARTED = "not_started"
    RUNNING = "running"
    STOPPED = "stopped"
    #: The worker gave up after too many consecutive failed sends.
    FAILED = "failed"


@dataclass(frozen=True)
class LiveViewStats:
    """Counters of a :class:`LiveView`.

    Attributes
    ----------
    status : LiveViewStatus
    frames_pushed : int
        States handed to :meth:`LiveView.push`.
    frames_drawn : int
        States sent to meshcat.
    frames_dropped : int
        States replaced by a newer one before they were drawn.
    frames_rejected : int
        Pushed states with non-finite entries (not drawn).
    send_errors : int
        Failed or timed-out draws.
    last_error : str
        Text of the last send error, ``""`` if none.
    """

    status: LiveViewStatus
    frames_pushed: int
    frames_drawn: int
    frames_dropped: int
    frames_rejected: int
    send_errors: int
    last_error: str


class LiveView:
    """Draw a rig's state in meshcat at a display rate, from a worker thread.

    Parameters
    ----------
    rig : str
        ``"pendulum"``, ``"macha"`` or ``"tora"``.
    geometry : optional
        Drawing dimensions (:func:`viz.geometry.geometry_for`).
    display_rate_hz : float
        Draws per second, in (0, 60].
    queue_size : int
        Frames kept waiting; older ones are dropped (>= 1).
    send_timeout_s : float
        Timeout of each meshcat request [s].
    max_consecutive_errors : int
        The worker stops (status ``FAILED``) after this many failed draws in a row.
    visualizer_factory : callable, optional
        ``() -> meshcat.Visualizer``, called in the worker thread. Default: a window on a
        meshcat server this view starts (and stops by pid in :meth:`close`), or on ``zmq_url``.
    zmq_url : str, optional
        An already running meshcat server to draw on instead of starting one.
    """

    def __init__(
        self,
        rig: str,
        *,
        geometry: RigGeometry | None = None,
        display_rate_hz: float = 30.0,
        queue_size: int = 4,
        send_timeout_s: float = 1.0,
        max_consecutive_errors: int = 10,
        visualizer_factory: Callable[[], Any] | None = None,
        zmq_url: str | None = None,
    ) -> None:
        rate = check_positive("display_rate_hz", display_rate_hz)
        if rate > MAX_DISPLAY_RATE_HZ:
            raise BadArgument("display_rate_hz", f"a rate in (0, {MAX_DISPLAY_RATE_HZ:g}] Hz", rate)
        if int(queue_size) < 1:
            raise BadArgument("queue_size", "an integer >= 1", queue_size)
        if int(max_consecutive_errors) < 1:
            raise BadArgument("max_consecutive_errors", "an integer >= 1", max_consecutive_errors)
        self.geometry = geometry if geometry is not None else geometry_for(rig)
        self.rig = rig
        self._state_sizes = STATE_SIZES[rig]
        self.display_period_s = 1.0 / rate
        self.send_timeout_s = check_positive("send_timeout_s", send_timeout_s)
        self.max_consecutive_errors = int(max_consecutive_errors)
        self._factory = visualizer_factory
        self._zmq_url = zmq_url
        self._server: Any = None
        self._frames: collections.deque[tuple[float, np.ndarray]] = collections.deque(
            maxlen=int(queue_size)
        )
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._status = LiveViewStatus.NOT_STARTED
        self._counts = {"pushed": 0, "drawn": 0, "dropped": 0, "rejected": 0, "errors": 0}
        self._last_error = ""
        self._last_drawn: tuple[float, np.ndarray] | None = None
        self.web_url = ""

    # -- producer side -------------------------------------------------------------------------
    def push(self, t: float, x: ArrayLike) -> None:
        """Offer the state ``x`` (shape ``(4,)``, SI) at time ``t`` [s]; never blocks.

        Non-finite states are counted (``frames_rejected``) and not drawn.

        Raises
        ------
        StateShapeError
            If ``x`` has the wrong length (a programming error, not a run-time condition).
        """
        state = np.array(x, dtype=float).reshape(-1)
        if state.shape[0] not in self._state_sizes:
            sizes = " or ".join(f"({n},)" for n in self._state_sizes)
            raise StateShapeError("x", f"shape {sizes}", str(np.shape(x)))
        with self._lock:
            self._counts["pushed"] += 1
            if not np.all(np.isfinite(state)):
                self._counts["rejected"] += 1
                return
            if len(self._frames) == self._frames.maxlen:
                self._counts["dropped"] += 1
            self._frames.append((float(t), state))
        self._wake.set()

    def play(self, t: ArrayLike, x: ArrayLike, *, realtime_factor: float = 1.0) -> int:
        """Push a recorded history ``(t, x)`` paced at ``realtime_factor`` × real time.

        Parameters
        ----------
        t : array_like, shape (N,)
            Sample times [s], non-decreasing.
        x : array_like, shape (N, n)
            States.
        realtime_factor : float
            2.0 plays twice as fast.

        Returns
        -------
        int
            Samples pushed (stops early if the view is closed).
        """
        factor = check_positive("realtime_factor", realtime_factor)
        times = np.asarray(t, dtype=float).reshape(-1)
        states = np.asarray(x, dtype=float)
        if states.ndim != 2 or states.shape[0] != times.shape[0]:
            raise StateShapeError("x", f"shape ({times.shape[0]}, n) to match t", str(states.shape))
        start = time.monotonic()
        for k in range(times.shape[0]):
            if self._stop.is_set():
                return k
            delay = (times[k] - times[0]) / factor - (time.monotonic() - start)
            if delay > 0:
                self._stop.wait(delay)
            self.push(float(times[k]), states[k])
        return int(times.shape[0])

    def callback(self) -> Callable[[float, ArrayLike], None]:
        """Return :meth:`push` as a plain ``(t, x) -> None`` hook for simulators and runners."""
        return self.push

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self) -> LiveView:
        """Start the meshcat server (unless given one) and the drawing thread."""
        if self._thread is not None:
            return self
        if self._factory is None:
            from viz.server import MeshcatServer, ZmqWindow

            if self._zmq_url is None:
                self._server = MeshcatServer(request_timeout_s=self.send_timeout_s).start()
                self.web_url = self._server.web_url
                self._factory = self._server.visualizer
            else:
                url, timeout_s = self._zmq_url, self.send_timeout_s

                def factory() -> Any:
                    import meshcat

                    return meshcat.Visualizer(window=ZmqWindow(url, timeout_s=timeout_s))

                self._factory = factory
        self._status = LiveViewStatus.RUNNING
        self._thread = threading.Thread(target=self._run, name=f"live-view-{self.rig}", daemon=True)
        self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> LiveViewStats:
        """Stop the worker (waiting at most ``timeout_s`` [s]) and any server this view started."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                logger.warning("live view worker did not stop within %g s", timeout_s)
        if self._status is LiveViewStatus.RUNNING:
            self._status = LiveViewStatus.STOPPED
        if self._server is not None:
            self._server.stop()
            self._server = None
        return self.stats()

    def __enter__(self) -> LiveView:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def stats(self) -> LiveViewStats:
        """Snapshot of the counters."""
        with self._lock:
            c = dict(self._counts)
        return LiveViewStats(
            status=self._status,
            frames_pushed=c["pushed"],
            frames_drawn=c["drawn"],
            frames_dropped=c["dropped"],
            frames_rejected=c["rejected"],
            send_errors=c["errors"],
            last_error=self._last_error,
        )

    @property
    def last_drawn(self) -> tuple[float, np.ndarray] | None:
        """``(t, x)`` of the last frame sent to meshcat, or ``None``."""
        return self._last_drawn

    def jupyter_cell(self, height: int = 400) -> Any:
        """An IPython HTML iframe of the live viewer; make it the last line of a notebook cell."""
        from IPython.display import HTML

        return HTML(
            f'<iframe src="{self.web_url}" style="width: 100%; height: {int(height)}px; '
            'border: none"></iframe>'
        )

    # -- worker --------------------------------------------------------------------------------
    def _take_newest(self) -> tuple[float, np.ndarray] | None:
        with self._lock:
            if not self._frames:
                return None
            newest = self._frames.pop()
            self._counts["dropped"] += len(self._frames)
            self._frames.clear()
            return newest

    def _run(self) -> None:
        from viz.scenes import build_scene, draw_state

        assert self._factory is not None, "start() sets the factory"
        try:
            vis = self._factory()
            scene = build_scene(vis, self.rig, self.geometry)
        except Exception as exc:  # a thread boundary: report every failure, never die silently
            self._fail(f"could not set up the scene: {exc}")
            return
        consecutive = 0
        next_draw = time.monotonic()
        while not self._stop.is_set():
            delay = next_draw - time.monotonic()
            if delay > 0:
                # Hold the display rate: frames pushed meanwhile wait (and get replaced).
                self._stop.wait(delay)
                continue
            self._wake.clear()
            frame = self._take_newest()
            if frame is None:
                self._wake.wait(self.display_period_s)
                continue
            next_draw = time.monotonic() + self.display_period_s
            try:
                draw_state(vis, scene, frame[1])
            except Exception as exc:  # thread boundary (zmq errors are not OSError)
                consecutive += 1
                with self._lock:
                    self._counts["errors"] += 1
                self._last_error = str(exc)
                logger.warning("live view draw failed (%d in a row): %s", consecutive, exc)
                if consecutive >= self.max_consecutive_errors:
                    self._fail(f"{consecutive} draws in a row failed; last: {exc}")
                    return
                continue
            consecutive = 0
            self._last_drawn = frame
            with self._lock:
                self._counts["drawn"] += 1

    def _fail(self, message: str) -> None:
        self._last_error = message
        self._status = LiveViewStatus.FAILED
        logger.error("live view stopped: %s", message)
