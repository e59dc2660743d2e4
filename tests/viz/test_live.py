"""The live view: the producer never waits on the browser; the newest frame is what is drawn."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest
import umsgpack

from viz.errors import BadArgument, StateShapeError
from viz.live import LiveView, LiveViewStatus
from viz.poses import body_poses

pytestmark = pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated")


class _GatedVisualizer:
    """Stands in for meshcat.Visualizer: every call waits until the gate opens."""

    def __init__(self, gate: threading.Event, entered: threading.Event) -> None:
        self.gate, self.entered = gate, entered
        self.transforms: dict[str, np.ndarray] = {}
        self.path = ""

    def __getitem__(self, path: str) -> _GatedVisualizer:
        child = type(self)(self.gate, self.entered)
        child.transforms, child.path = self.transforms, f"{self.path}/{path}"
        return child

    def set_object(self, *_: Any) -> None:
        self.entered.set()
        assert self.gate.wait(30)

    def set_transform(self, matrix: np.ndarray) -> None:
        self.entered.set()
        assert self.gate.wait(30)
        self.transforms[self.path] = matrix

    def set_property(self, *_: Any) -> None:
        pass


def _wait_until(predicate: Any, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def test_push_never_waits_for_a_stuck_viewer_and_the_newest_frame_wins() -> None:
    gate, entered = threading.Event(), threading.Event()
    fake = _GatedVisualizer(gate, entered)
    view = LiveView("pendulum", visualizer_factory=lambda: fake, queue_size=3, display_rate_hz=60)
    view.start()
    try:
        assert entered.wait(10), "worker never reached the viewer"
        # The worker is now blocked inside a meshcat call; 500 pushes must still all return.
        producer = threading.Thread(
            target=lambda: [view.push(0.001 * k, [0.0, 0.0, 0.001 * k, 0.0]) for k in range(500)]
        )
        producer.start()
        producer.join(10)
        assert not producer.is_alive(), "push blocked while the viewer was stuck"
        assert view.stats().frames_drawn == 0
        gate.set()
        assert _wait_until(lambda: view.last_drawn is not None and view.last_drawn[0] == 0.499)
    finally:
        stats = view.close()
    assert stats.frames_pushed == 500 and stats.frames_rejected == 0
    assert stats.frames_drawn >= 1 and stats.frames_dropped >= 500 - 3 - stats.frames_drawn
    cart = fake.transforms["/frictionlab/pendulum/cart"]
    np.testing.assert_allclose(cart, body_poses("pendulum", [0, 0, 0.499, 0])["cart_to_world"])
    assert stats.status is LiveViewStatus.STOPPED


def test_non_finite_states_are_rejected_not_drawn() -> None:
    gate, entered = threading.Event(), threading.Event()
    gate.set()
    with LiveView("macha", visualizer_factory=lambda: _GatedVisualizer(gate, entered)) as view:
        view.push(0.0, [np.nan, 0, 0, 0])
        view.push(0.1, [0.5, 0.1, 0, 0])
        assert _wait_until(lambda: view.last_drawn is not None)
    assert view.stats().frames_rejected == 1
    assert view.last_drawn is not None and view.last_drawn[0] == 0.1


def test_a_failing_viewer_stops_the_worker_with_a_status() -> None:
    class Broken(_GatedVisualizer):
        def set_transform(self, matrix: np.ndarray) -> None:
            raise OSError("socket gone")

    gate, entered = threading.Event(), threading.Event()
    gate.set()
    view = LiveView("tora", visualizer_factory=lambda: Broken(gate, entered)).start()
    assert _wait_until(lambda: view.stats().status is LiveViewStatus.FAILED)
    stats = view.close()
    assert stats.status is LiveViewStatus.FAILED and "socket gone" in stats.last_error


def test_bad_arguments_are_named() -> None:
    with pytest.raises(BadArgument, match=r"display_rate_hz: expected a rate in \(0, 60\] Hz"):
        LiveView("pendulum", display_rate_hz=120)
    view = LiveView("pendulum", visualizer_factory=lambda: None)
    with pytest.raises(StateShapeError, match=r"x: expected shape \(4,\)"):
        view.push(0.0, [1.0, 2.0])


def test_live_view_draws_on_a_real_meshcat_server(meshcat_server: Any) -> None:
    with LiveView("tora", zmq_url=meshcat_server.zmq_url, display_rate_hz=50) as view:
        view.push(0.0, [0.02, 0.0, 0.3, 0.0])
        assert _wait_until(lambda: view.stats().frames_drawn >= 1)
    assert view.stats().send_errors == 0
    # Read the server's scene tree back through its static page: the cart is where we put it.
    html = meshcat_server.window().get_scene()
    import base64
    import re

    commands = [
        umsgpack.unpackb(base64.b64decode(c))
        for c in re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html)
    ]
    cart = [
        c
        for c in commands
        if c.get("path") == "/meshcat/frictionlab/tora/cart" and c["type"] == "set_transform"
    ]
    matrix = np.array(cart[-1]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(matrix, body_poses("tora", [0.02, 0, 0.3, 0])["cart_to_world"])


def test_play_pushes_a_recorded_history_in_order() -> None:
    gate, entered = threading.Event(), threading.Event()
    gate.set()
    t = np.linspace(0.0, 0.2, 21)
    x = np.column_stack([0 * t, 0 * t, t, 0 * t])
    with LiveView("pendulum", visualizer_factory=lambda: _GatedVisualizer(gate, entered)) as view:
        assert view.play(t, x, realtime_factor=4.0) == 21
        assert _wait_until(lambda: view.last_drawn is not None and view.last_drawn[0] == 0.2)
    assert view.stats().frames_pushed == 21
