"""Serial protocol, transports, rig emulator, real-time runner and run logs.

The wire protocol is documented byte by byte in ``docs/protocol.md``. Nothing here imports
pyserial at import time (:class:`SerialLink` imports it when a link is opened), and the rig
models are imported by the emulator only when one is built. The names below are loaded on
first use (PEP 562), so ``import hw_io.runlog`` (e.g. in viz) does not pull in the controllers,
python-control or SciPy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hw_io.cobs import (
        cobs_decode,
        cobs_encode,
    )
    from hw_io.command_frame import (
        CommandFrameEncoder,
    )
    from hw_io.crc import (
        crc16_ccitt_false,
    )
    from hw_io.device_safety import (
        DeviceSafety,
        SoftLimit,
    )
    from hw_io.emulator import (
        AppliedEvent,
        EmulatorConfig,
        EmulatorProcess,
        EmulatorReport,
        FaultInjection,
        RigEmulator,
    )
    from hw_io.errors import (
        CobsDecodeError,
        CrcMismatch,
        DeviceFault,
        EmulatorError,
        FrameError,
        HandshakeMismatch,
        LinkClosed,
        LinkTimeout,
        PayloadError,
        RigLinkError,
        RunLogError,
        WatchdogTooShort,
    )
    from hw_io.heartbeat import (
        DEVICE_UNRESPONSIVE_TIMEOUT_S,
        HOST_HEARTBEAT_INTERVAL_S,
        HOST_LOST_TIMEOUT_S,
        HeartbeatSchedule,
    )
    from hw_io.messages import (
        SCHEMA_HASH,
        ActuatorCommand,
        Arm,
        ChannelInfo,
        DeviceFlags,
        Disarm,
        EStop,
        EStopReason,
        FaultCode,
        FaultReport,
        Heartbeat,
        Hello,
        HelloRequest,
        MessageType,
        SensorSample,
        TimeSyncReply,
        TimeSyncRequest,
    )
    from hw_io.protocol import (
        MAX_FRAME_BYTES,
        PROTOCOL_VERSION,
        DecoderStats,
        Frame,
        StreamDecoder,
        decode_frame,
        encode_frame,
    )
    from hw_io.pseudo_terminal import (
        PtyEndpoint,
    )
    from hw_io.realtime import (
        DeadlineClock,
        RealtimeReport,
        RealtimeSettings,
        ThreadProbe,
        ThreadUsage,
        realtime_context,
    )
    from hw_io.runlog import (
        Column,
        RunLog,
        RunLogEvent,
        RunLogWriter,
        load_run_log,
        write_trajectory_log,
    )
    from hw_io.runner import (
        OutOfRange,
        RunOptions,
        RunSummary,
        StopReason,
        run,
    )
    from hw_io.session import (
        RigSession,
        TimeSyncResult,
    )
    from hw_io.transport import (
        ByteChannel,
        SerialLink,
        usb_latency_timer_ms,
        warn_if_high_latency_timer,
    )

#: Public name → defining module, imported on first attribute access.
_EXPORTS: dict[str, str] = {
    "cobs_decode": "hw_io.cobs",
    "CommandFrameEncoder": "hw_io.command_frame",
    "cobs_encode": "hw_io.cobs",
    "crc16_ccitt_false": "hw_io.crc",
    "DeviceSafety": "hw_io.device_safety",
    "SoftLimit": "hw_io.device_safety",
    "AppliedEvent": "hw_io.emulator",
    "EmulatorConfig": "hw_io.emulator",
    "EmulatorProcess": "hw_io.emulator",
    "EmulatorReport": "hw_io.emulator",
    "FaultInjection": "hw_io.emulator",
    "RigEmulator": "hw_io.emulator",
    "CobsDecodeError": "hw_io.errors",
    "CrcMismatch": "hw_io.errors",
    "DeviceFault": "hw_io.errors",
    "EmulatorError": "hw_io.errors",
    "FrameError": "hw_io.errors",
    "HandshakeMismatch": "hw_io.errors",
    "LinkClosed": "hw_io.errors",
    "LinkTimeout": "hw_io.errors",
    "PayloadError": "hw_io.errors",
    "RigLinkError": "hw_io.errors",
    "RunLogError": "hw_io.errors",
    "WatchdogTooShort": "hw_io.errors",
    "DEVICE_UNRESPONSIVE_TIMEOUT_S": "hw_io.heartbeat",
    "HOST_HEARTBEAT_INTERVAL_S": "hw_io.heartbeat",
    "HOST_LOST_TIMEOUT_S": "hw_io.heartbeat",
    "HeartbeatSchedule": "hw_io.heartbeat",
    "SCHEMA_HASH": "hw_io.messages",
    "ActuatorCommand": "hw_io.messages",
    "Arm": "hw_io.messages",
    "ChannelInfo": "hw_io.messages",
    "DeviceFlags": "hw_io.messages",
    "Disarm": "hw_io.messages",
    "EStop": "hw_io.messages",
    "EStopReason": "hw_io.messages",
    "FaultCode": "hw_io.messages",
    "FaultReport": "hw_io.messages",
    "Heartbeat": "hw_io.messages",
    "Hello": "hw_io.messages",
    "HelloRequest": "hw_io.messages",
    "MessageType": "hw_io.messages",
    "SensorSample": "hw_io.messages",
    "TimeSyncReply": "hw_io.messages",
    "TimeSyncRequest": "hw_io.messages",
    "MAX_FRAME_BYTES": "hw_io.protocol",
    "PROTOCOL_VERSION": "hw_io.protocol",
    "DecoderStats": "hw_io.protocol",
    "Frame": "hw_io.protocol",
    "StreamDecoder": "hw_io.protocol",
    "decode_frame": "hw_io.protocol",
    "encode_frame": "hw_io.protocol",
    "PtyEndpoint": "hw_io.pseudo_terminal",
    "DeadlineClock": "hw_io.realtime",
    "RealtimeReport": "hw_io.realtime",
    "RealtimeSettings": "hw_io.realtime",
    "ThreadProbe": "hw_io.realtime",
    "ThreadUsage": "hw_io.realtime",
    "realtime_context": "hw_io.realtime",
    "Column": "hw_io.runlog",
    "RunLog": "hw_io.runlog",
    "RunLogEvent": "hw_io.runlog",
    "RunLogWriter": "hw_io.runlog",
    "load_run_log": "hw_io.runlog",
    "write_trajectory_log": "hw_io.runlog",
    "OutOfRange": "hw_io.runner",
    "RunOptions": "hw_io.runner",
    "RunSummary": "hw_io.runner",
    "StopReason": "hw_io.runner",
    "run": "hw_io.runner",
    "RigSession": "hw_io.session",
    "TimeSyncResult": "hw_io.session",
    "ByteChannel": "hw_io.transport",
    "SerialLink": "hw_io.transport",
    "usb_latency_timer_ms": "hw_io.transport",
    "warn_if_high_latency_timer": "hw_io.transport",
}

__all__ = [
    "DEVICE_UNRESPONSIVE_TIMEOUT_S",
    "HOST_HEARTBEAT_INTERVAL_S",
    "HOST_LOST_TIMEOUT_S",
    "MAX_FRAME_BYTES",
    "PROTOCOL_VERSION",
    "SCHEMA_HASH",
    "ActuatorCommand",
    "AppliedEvent",
    "Arm",
    "ByteChannel",
    "ChannelInfo",
    "CobsDecodeError",
    "Column",
    "CommandFrameEncoder",
    "CrcMismatch",
    "DeadlineClock",
    "DecoderStats",
    "DeviceFault",
    "DeviceFlags",
    "DeviceSafety",
    "Disarm",
    "EStop",
    "EStopReason",
    "EmulatorConfig",
    "EmulatorError",
    "EmulatorProcess",
    "EmulatorReport",
    "FaultCode",
    "FaultInjection",
    "FaultReport",
    "Frame",
    "FrameError",
    "HandshakeMismatch",
    "Heartbeat",
    "HeartbeatSchedule",
    "Hello",
    "HelloRequest",
    "LinkClosed",
    "LinkTimeout",
    "MessageType",
    "OutOfRange",
    "PayloadError",
    "PtyEndpoint",
    "RealtimeReport",
    "RealtimeSettings",
    "RigEmulator",
    "RigLinkError",
    "RigSession",
    "RunLog",
    "RunLogError",
    "RunLogEvent",
    "RunLogWriter",
    "RunOptions",
    "RunSummary",
    "SensorSample",
    "SerialLink",
    "SoftLimit",
    "StopReason",
    "StreamDecoder",
    "ThreadProbe",
    "ThreadUsage",
    "TimeSyncReply",
    "TimeSyncRequest",
    "TimeSyncResult",
    "WatchdogTooShort",
    "cobs_decode",
    "cobs_encode",
    "crc16_ccitt_false",
    "decode_frame",
    "encode_frame",
    "load_run_log",
    "realtime_context",
    "run",
    "usb_latency_timer_ms",
    "warn_if_high_latency_timer",
    "write_trajectory_log",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'hw_io' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
