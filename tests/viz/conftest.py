"""Fixtures of the viz tests: a meshcat server owned by pid, stopped after the session."""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator

import pytest

with warnings.catch_warnings():
    # meshcat 0.3.2's server module imports zmq.eventloop.ioloop, deprecated since pyzmq 17;
    # importing it once here keeps that known, harmless warning out of every test report.
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat  # noqa: F401

from viz.server import MeshcatServer


@pytest.fixture(scope="session")
def meshcat_server() -> Iterator[MeshcatServer]:
    """A running ``meshcat.servers.zmqserver`` subprocess; killed by pid at teardown."""
    server = MeshcatServer(start_timeout_s=30.0, request_timeout_s=10.0).start()
    pid = server.pid
    try:
        yield server
    finally:
        server.stop()
        assert pid is not None
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
