"""The meshcat server owned by pid and the client window's timeouts."""

from __future__ import annotations

import os
import socket
from typing import Any

import numpy as np
import pytest

from viz.errors import MeshcatServerError, MeshcatTimeout
from viz.server import MeshcatServer, ZmqWindow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_silent_server_is_stopped_by_pid_and_reported() -> None:
    server = MeshcatServer(start_timeout_s=0.001)
    with pytest.raises(
        MeshcatServerError, match=r"gave no URLs within 0\.001 s \(pid \d+\)"
    ) as info:
        server.start()
    pid = info.value.pid
    assert pid is not None and server.pid is None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_requests_to_nobody_time_out_instead_of_hanging() -> None:
    with pytest.raises(MeshcatTimeout, match=r"did not answer 'url' within 0\.2 s") as info:
        ZmqWindow(f"tcp://127.0.0.1:{_free_port()}", timeout_s=0.2)
    assert info.value.timeout_s == 0.2 and info.value.request == "url"


def test_window_recovers_from_a_timeout() -> None:
    from meshcat.commands import SetTransform
    from meshcat.path import Path as MeshcatPath

    window = ZmqWindow(f"tcp://127.0.0.1:{_free_port()}", timeout_s=0.1, web_url="unused")
    command = SetTransform(np.eye(4), MeshcatPath(("meshcat", "probe")))
    # A REQ socket that sent without an answer refuses to send again (EFSM); the window
    # rebuilds it, so every later request also ends in a clean timeout, not a zmq error.
    for _ in range(2):
        with pytest.raises(MeshcatTimeout, match="set_transform"):
            window.send(command)
    window.close()


def test_window_sends_and_reads_the_scene(meshcat_server: Any) -> None:
    from meshcat.commands import SetTransform
    from meshcat.path import Path as MeshcatPath

    window = meshcat_server.window(timeout_s=5.0)
    window.send(SetTransform(np.eye(4), MeshcatPath(("meshcat", "probe"))))
    assert "<!DOCTYPE html>" in window.get_scene()
    window.close()


def test_stop_is_idempotent_and_not_running_is_an_error() -> None:
    server = MeshcatServer()
    server.stop()
    with pytest.raises(MeshcatServerError, match="not running"):
        server.window()
