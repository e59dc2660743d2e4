"""Transports through pyserial (loop://, a real pty) and the USB latency-timer check."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import pytest

from hw_io.errors import LinkClosed
from hw_io.pseudo_terminal import PtyEndpoint
from hw_io.transport import SerialLink, usb_latency_timer_ms, warn_if_high_latency_timer


def test_pty_passes_every_byte_value_both_ways_in_raw_mode() -> None:
    payload = bytes(range(256)) * 8  # includes XON/XOFF, CR, LF, ^C, ^D, 0x00
    with PtyEndpoint() as device, SerialLink(device.slave_path) as host:
        device.write(payload)
        got = b""
        while len(got) < len(payload) and host.wait_readable(1.0):
            got += host.read_available()
        assert got == payload
        host.write(payload)
        got = b""
        while len(got) < len(payload) and device.wait_readable(1.0):
            got += device.read_available()
        assert got == payload


def test_reads_do_not_block_and_wait_times_out() -> None:
    with PtyEndpoint() as device, SerialLink(device.slave_path) as host:
        assert host.read_available() == b""
        assert host.wait_readable(0.01) is False
    with SerialLink("loop://") as loop:
        assert loop.wait_readable(0.01) is False
        loop.write(b"\x01\x02")
        assert loop.wait_readable(0.5) and loop.read_available() == b"\x01\x02"


def test_device_end_counts_what_landed_and_settles_what_is_in_flight() -> None:
    with PtyEndpoint() as device, SerialLink(device.slave_path) as host:
        assert device.pending() == 0 and device.read_available() == b""
        assert device.wait_readable(0.005) is False
        host.write(b"\x00abc\x00")
        device.settle_input()  # what the host wrote has reached the device end now
        assert device.pending() == 5
        assert device.wait_readable(0.0) is True  # no sleep when bytes are there
        assert device.read_available() == b"\x00abc\x00" and device.pending() == 0


def test_opening_a_missing_port_raises_link_closed() -> None:
    with pytest.raises(LinkClosed, match="/dev/does-not-exist"):
        SerialLink("/dev/does-not-exist")
    with pytest.raises(ValueError, match="url"):
        SerialLink("")


def test_latency_timer_is_read_from_sysfs_and_warned_about(tmp_path: Path) -> None:
    (tmp_path / "ttyUSB7").mkdir()
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("16\n")
    assert usb_latency_timer_ms("/dev/ttyUSB7", sysfs_root=tmp_path) == 16
    with pytest.warns(RuntimeWarning, match="latency timer of /dev/ttyUSB7 is 16 ms"):
        warn_if_high_latency_timer("/dev/ttyUSB7", sysfs_root=tmp_path)
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_if_high_latency_timer("/dev/ttyUSB7", sysfs_root=tmp_path) == 1
    assert usb_latency_timer_ms("/dev/pts/3", sysfs_root=tmp_path) is None
    assert usb_latency_timer_ms("socket://localhost:1", sysfs_root=tmp_path) is None


def test_write_blocked_by_a_full_buffer_times_out() -> None:
    from hw_io.errors import LinkTimeout

    with PtyEndpoint() as device, SerialLink(device.slave_path, write_timeout_s=0.05) as host:
        with pytest.raises(LinkTimeout) as info:
            for _ in range(10_000):  # nobody reads the device side: the pty buffer fills
                host.write(b"\x55" * 1024)
        assert info.value.timeout_s == 0.05
        assert len(device.read_available()) > 1024  # what fitted did arrive


def test_socket_url_reads_a_burst_in_one_call_and_sees_the_peer_close() -> None:
    import socket

    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(5.0)
    try:
        with SerialLink(f"socket://127.0.0.1:{server.getsockname()[1]}") as host:
            peer, _ = server.accept()
            burst = bytes(range(256)) * 12  # 3072 bytes, ~150 sample frames' worth
            peer.sendall(burst)
            assert host.wait_readable(1.0)
            time.sleep(0.05)  # all of it is in the socket buffer (loopback)
            # pyserial's socket reports 1 waiting byte; the whole burst comes in one call.
            assert host.read_available() == burst
            peer.close()
            assert host.wait_readable(1.0)
            with pytest.raises(LinkClosed, match="disconnected"):
                host.read_available()
    finally:
        server.close()
