"""Fixtures of the viz tests: a meshcat server owned by pid, stopped after the session."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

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
