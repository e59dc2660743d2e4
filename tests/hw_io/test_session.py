"""Host session and runner start-up against hand-made devices on a real pty."""

from __future__ import annotations

import dataclasses
import math
import struct
import threading

import control
import pytest

from controllers import LTIController
from hw_io.emulator import EmulatorConfig, RigEmulator
from hw_io.errors import HandshakeMismatch, LinkTimeout, PayloadError
from hw_io.messages import SCHEMA_HASH, ChannelInfo, Hello, HelloRequest, SensorSample
from hw_io.protocol import PROTOCOL_VERSION, StreamDecoder, encode_frame
from hw_io.pseudo_terminal import PtyEndpoint
from hw_io.runner import RunOptions, run
from hw_io.session import RigSession
from hw_io.transport import SerialLink


def _fake_device(endpoint: PtyEndpoint, hello: Hello, stop: threading.Event) -> None:
    """Answer every HelloRequest with ``hello`` (a firmware built from another schema)."""
    decoder = StreamDecoder()
    seq = 0
    while not stop.is_set():
        if endpoint.wait_readable(0.05):
            for frame in decoder.feed(endpoint.read_available()):
                if isinstance(frame.message, HelloRequest):
                    endpoint.write(encode_frame(hello, seq=seq, timestamp_us=seq))
                    seq += 1


def test_handshake_refuses_a_device_with_another_schema() -> None:
    other = Hello(
        PROTOCOL_VERSION,
        SCHEMA_HASH ^ 0x1,
        "pendulum",
        500.0,
        0.006,
        (ChannelInfo("alpha", "rad"),),
        (ChannelInfo("u", "V", -10.0, 10.0),),
    )
    stop = threading.Event()
    with PtyEndpoint() as device:
        thread = threading.Thread(target=_fake_device, args=(device, other, stop), daemon=True)
        thread.start()
        try:
            with SerialLink(device.slave_path) as link:
                with pytest.raises(HandshakeMismatch) as info:
                    RigSession(link).handshake(timeout_s=2.0)
        finally:
            stop.set()
            thread.join(5.0)
    assert info.value.field == "schema_hash"
    assert (info.value.expected, info.value.received) == (SCHEMA_HASH, SCHEMA_HASH ^ 0x1)


def _handshake_with(hello: Hello) -> RigSession:
    """Handshake a fresh session with a fake device answering ``hello``; return the session."""
    stop = threading.Event()
    with PtyEndpoint() as device:
        thread = threading.Thread(target=_fake_device, args=(device, hello, stop), daemon=True)
        thread.start()
        try:
            with SerialLink(device.slave_path) as link:
                session = RigSession(link)
                session.handshake(timeout_s=2.0)
                return session
        finally:
            stop.set()
            thread.join(5.0)


def _hello(interval_s: float, lost_s: float) -> Hello:
    return Hello(
        PROTOCOL_VERSION,
        SCHEMA_HASH,
        "pendulum",
        500.0,
        0.006,
        (ChannelInfo("alpha", "rad"),),
        (ChannelInfo("u", "V", -10.0, 10.0),),
        heartbeat_interval_s=interval_s,
        host_lost_timeout_s=lost_s,
    )


@pytest.mark.parametrize(
    ("interval_s", "lost_s", "host_interval_ns"),
    [
        (0.03, 0.15, 30_000_000),  # the device asks for more: the host heartbeats that often
        (1.0, 5.0, 100_000_000),  # it asks for less: the host keeps its own (faster) 0.1 s
    ],
)
def test_host_heartbeats_at_least_as_often_as_the_device_announces(
    interval_s: float, lost_s: float, host_interval_ns: int
) -> None:
    session = _handshake_with(_hello(interval_s, lost_s))
    assert session.hello is not None
    assert (session.hello.heartbeat_interval_s, session.hello.host_lost_timeout_s) == (
        pytest.approx(interval_s),
        pytest.approx(lost_s),
    )
    assert session.heartbeats.interval_ns == host_interval_ns


@dataclasses.dataclass(frozen=True)
class _UncheckedHello(Hello):
    """A Hello from firmware that announces whatever it likes (our ``Hello.pack`` refuses)."""

    raw_interval_us: int = 0
    raw_lost_us: int = 0

    def pack(self) -> bytes:
        payload = bytearray(_hello(0.1, 0.5).pack())
        # u8 version, u32 schema hash, f32 rate, u32 watchdog µs, then the two heartbeat fields.
        struct.pack_into("<II", payload, 13, self.raw_interval_us, self.raw_lost_us)
        return bytes(payload)


@pytest.mark.parametrize(
    ("interval_us", "lost_us", "words"),
    [
        (100_000, 150_000, "host_lost_timeout_s must be finite and in [2 x"),
        (1, 2, "heartbeat_interval_s must be finite and in [0.001, 60] s"),
        (0, 500_000, "heartbeat_interval_s must be finite and in [0.001, 60] s"),
        (100_000, 4_000_000_000, "host_lost_timeout_s must be finite and in [2 x"),
    ],
)
def test_handshake_refuses_heartbeat_values_out_of_range(
    interval_us: int, lost_us: int, words: str
) -> None:
    firmware = dataclasses.replace(
        _UncheckedHello(*dataclasses.astuple(_hello(0.1, 0.5))[:7]),
        raw_interval_us=interval_us,
        raw_lost_us=lost_us,
    )
    with pytest.raises(HandshakeMismatch) as info:
        _handshake_with(firmware)
    assert info.value.field == "heartbeat_interval_s, host_lost_timeout_s"
    assert info.value.received == (pytest.approx(interval_us * 1e-6), pytest.approx(lost_us * 1e-6))
    assert words in str(info.value)


@pytest.mark.parametrize(("interval_s", "lost_s"), [(5000.0, 1e4), (1e-7, 0.5), (0.1, 0.15)])
def test_emulator_refuses_to_announce_heartbeat_values_out_of_range(
    interval_s: float, lost_s: float
) -> None:
    with pytest.raises(ValueError, match="must be finite and in"):
        EmulatorConfig("pendulum", heartbeat_interval_s=interval_s, host_lost_timeout_s=lost_s)


@pytest.mark.parametrize(("interval_s", "lost_s"), [(5000.0, 1e4), (1e-7, 0.5), (0.1, math.inf)])
def test_hello_refuses_values_the_u32_microsecond_fields_cannot_carry(
    interval_s: float, lost_s: float
) -> None:
    with pytest.raises(PayloadError, match=r"must be finite and in \[1e-06, 4294.97\] s"):
        _hello(interval_s, lost_s).pack()


def test_silent_device_times_out_the_handshake() -> None:
    with PtyEndpoint() as device, SerialLink(device.slave_path) as link:
        with pytest.raises(LinkTimeout) as info:
            RigSession(link).handshake(timeout_s=0.3, retry_s=0.1)
        requests = StreamDecoder().feed(device.read_available())
    assert info.value.waiting_for == "Hello" and info.value.timeout_s == 0.3
    assert len(requests) >= 2 and all(isinstance(f.message, HelloRequest) for f in requests)


def test_controller_sample_time_must_match_the_loop_rate() -> None:
    K = control.ss([[0.0]], [[0.0]], [[0.0]], [[1.0]], 0.01)
    with pytest.raises(ValueError, match=r"sample_time is 0\.01 s but the loop runs at 500 Hz"):
        run(LTIController(K), "loop://", RunOptions(rate_hz=500.0, duration_s=1.0))


def test_emulator_serves_through_a_pyserial_port_too() -> None:
    pytest.importorskip("plants", reason="the emulator needs the plants package")
    # The device end opened by URL, as `frictionlab emulate --port URL` does; the host end is
    # the pty master here.
    with PtyEndpoint() as host_end:
        device_link = SerialLink(host_end.slave_path)
        config = EmulatorConfig("tora", rate_hz=200.0, fifo_priority=None)
        emulator = RigEmulator(config, device_link)
        stop = threading.Event()
        thread = threading.Thread(target=lambda: emulator.run(stop=stop), daemon=True)
        thread.start()
        try:
            session = RigSession(host_end)
            hello = session.handshake(timeout_s=5.0, expected_rig="tora")
            sync = session.time_sync(timeout_s=1.0)
            sample = session.wait_for(
                lambda f: isinstance(f.message, SensorSample), timeout_s=2.0, what="sample"
            )
        finally:
            stop.set()
            thread.join(10.0)
            device_link.close()
    assert [c.name for c in hello.sensors] == ["e", "e_dot", "theta", "theta_dot"]
    assert len(sample.message.values) == 4 and sync.round_trip_s > 0
