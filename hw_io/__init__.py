"""Serial protocol, transports, rig emulator, real-time runner and run logs.

The wire protocol is documented byte by byte in ``docs/protocol.md``. Nothing here imports
pyserial at import time (:class:`SerialLink` imports it when a link is opened), and the rig
models are imported by the emulator only when one is built.
"""

from hw_io.cobs import (
    cobs_decode,
    cobs_encode,
)
from hw_io.controller_registry import (
    REGISTRY,
    ControllerConfig,
    ControllerSpec,
    available_controllers,
    build_controller,
    load_controller_config,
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
    ControllerConfigError,
    CrcMismatch,
    EmulatorError,
    FrameError,
    HandshakeMismatch,
    LinkClosed,
    LinkTimeout,
    PayloadError,
    RigLinkError,
    RunLogError,
    UnknownController,
)
from hw_io.lqg_design import (
    LQGDesign,
    design_lqg,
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

__all__ = [
    "MAX_FRAME_BYTES",
    "PROTOCOL_VERSION",
    "REGISTRY",
    "SCHEMA_HASH",
    "ActuatorCommand",
    "AppliedEvent",
    "Arm",
    "ByteChannel",
    "ChannelInfo",
    "CobsDecodeError",
    "Column",
    "ControllerConfig",
    "ControllerConfigError",
    "ControllerSpec",
    "CrcMismatch",
    "DeadlineClock",
    "DecoderStats",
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
    "Hello",
    "HelloRequest",
    "LQGDesign",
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
    "TimeSyncReply",
    "TimeSyncRequest",
    "TimeSyncResult",
    "UnknownController",
    "available_controllers",
    "build_controller",
    "cobs_decode",
    "cobs_encode",
    "crc16_ccitt_false",
    "decode_frame",
    "design_lqg",
    "encode_frame",
    "load_controller_config",
    "load_run_log",
    "realtime_context",
    "run",
    "usb_latency_timer_ms",
    "warn_if_high_latency_timer",
    "write_trajectory_log",
]
