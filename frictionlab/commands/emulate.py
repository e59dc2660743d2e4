"""``frictionlab emulate``: serve a simulated rig on a pseudo-terminal (or a port) in real time.

Examples
--------
``frictionlab emulate pendulum --pty``   prints the pty path (e.g. ``/dev/pts/7``), then runs
until Ctrl-C; point ``frictionlab run pendulum --port /dev/pts/7 ...`` at it.
``frictionlab emulate pendulum --rate-hz 1000 --corrupt-rate 1e-3 --log device.fllog``
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hw_io.emulator import EmulatorConfig

RIGS = ("pendulum", "macha", "tora")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``emulate`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "emulate",
        help="serve a simulated rig on a pseudo-terminal, as its firmware would",
        description=(
            "Run the rig's nonlinear simulator in real time behind a serial link: sensor samples "
            "at the rig rate, commands applied with zero-order hold, device-side watchdog and "
            "soft limits. Prints the pty path to connect to."
        ),
    )
    parser.add_argument("rig", choices=RIGS, help="which rig")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="create a pseudo-terminal (default)")
    where.add_argument("--port", metavar="URL", help="serve on this port / pyserial URL instead")
    parser.add_argument("--rate-hz", type=float, default=500.0, help="sample rate [Hz]")
    parser.add_argument(
        "--watchdog-periods", type=float, default=3.0, help="command watchdog in sample periods"
    )
    parser.add_argument("--duration-s", type=float, default=math.inf, help="stop after [s]")
    parser.add_argument(
        "--x0", type=float, nargs="+", metavar="X", help="initial state (SI, state order)"
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of noise and faults")
    parser.add_argument("--no-sensors", action="store_true", help="noise-free measurements")
    parser.add_argument(
        "--no-hold-after-disarm",
        action="store_true",
        help="after a disarm let the rig move on freely (a pendulum falls, and the next arm is "
        "refused with SOFT_LIMIT) instead of holding it at x0 for the next run",
    )
    parser.add_argument("--log", metavar="FILE", help="device-side log of what was applied")
    parser.add_argument(
        "--heartbeat-interval-s",
        type=float,
        default=None,
        help="host heartbeat period the device announces and expects [s] (default 0.1)",
    )
    parser.add_argument(
        "--host-lost-timeout-s",
        type=float,
        default=None,
        help="no host heartbeat for this long ⇒ host lost; announced too (>= 2 intervals) "
        "[s] (default 0.5)",
    )
    parser.add_argument("--fifo-priority", type=int, default=60, help="SCHED_FIFO priority")
    parser.add_argument("--no-fifo", action="store_true", help="normal scheduler")
    parser.add_argument(
        "--cpu",
        type=int,
        action="append",
        help="pin to this CPU (repeatable); e.g. another CPU than 'frictionlab run --cpu'",
    )
    faults = parser.add_argument_group("fault injection")
    faults.add_argument("--corrupt-rate", type=float, default=0.0, help="per-byte corruption")
    faults.add_argument("--drop-rate", type=float, default=0.0, help="per-frame loss")
    faults.add_argument("--latency-s", type=float, default=0.0, help="added send delay [s]")
    faults.add_argument("--stall-at-s", type=float, default=math.nan, help="firmware stall [s]")
    faults.add_argument("--stall-s", type=float, default=0.0, help="stall length [s]")
    faults.add_argument(
        "--disconnect-at-s", type=float, default=math.nan, help="cut the link at [s]"
    )
    faults.add_argument(
        "--wedge-at-s",
        type=float,
        default=math.nan,
        help="firmware main loop wedges at [s] while samples go on streaming",
    )
    faults.add_argument("--wedge-s", type=float, default=0.0, help="wedge length [s]")
    parser.add_argument(
        "--disturbance-amplitude",
        type=float,
        default=0.0,
        metavar="A",
        help="harmonic disturbance A·sin(ωt) on the rig's disturbance input from the first arm "
        "(the TORA exosystem force F_d [N]); 0: none",
    )
    parser.add_argument(
        "--disturbance-omega",
        type=float,
        default=2.0 * math.pi,
        metavar="W",
        help="its angular frequency [rad/s] (default 2π: the TORA paper's 1 Hz)",
    )
    parser.add_argument("--json", action="store_true", help="print the final report as JSON")
    parser.set_defaults(func=run_emulate)
    return parser


def run_emulate(args: argparse.Namespace) -> int:
    """Run the emulator until Ctrl-C / SIGTERM or ``--duration-s``; print its report."""
    from dataclasses import asdict

    from frictionlab.output import print_json
    from hw_io.emulator import RigEmulator

    if not args.duration_s > 0:
        raise ValueError(
            f"--duration-s: expected > 0 s (default: until Ctrl-C); got {args.duration_s!r}"
        )
    try:
        config = _config(args)
    except ValueError as exc:
        # The configuration names its field; the user typed the option.
        field = str(exc).split(" ", 1)[0]
        raise ValueError(
            f"{_OPTION_OF[field]}: {exc}" if field in _OPTION_OF else str(exc)
        ) from exc
    if args.port:
        from hw_io.transport import SerialLink

        channel: Any = SerialLink(args.port)
        where = args.port
    else:
        from hw_io.pseudo_terminal import PtyEndpoint

        channel = PtyEndpoint()
        where = channel.slave_path
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        emulator = RigEmulator(config, channel)
        print(f"emulating {args.rig} at {args.rate_hz:g} Hz on {where}", flush=True)
        report = emulator.run(stop=stop, duration_s=args.duration_s)
    finally:
        channel.close()
    if args.json:
        print_json(asdict(report))
    else:
        for key, value in asdict(report).items():
            print(f"{key:>18}: {value}")
    sys.stdout.flush()
    return 0


#: EmulatorConfig / FaultInjection fields set from the command line, and their options.
_OPTION_OF = {
    "rate_hz": "--rate-hz",
    "watchdog_periods": "--watchdog-periods",
    "seed": "--seed",
    "disturbance_amplitude": "--disturbance-amplitude",
    "disturbance_omega_rad_s": "--disturbance-omega",
    "corrupt_rate": "--corrupt-rate",
    "drop_rate": "--drop-rate",
    "latency_s": "--latency-s",
    "stall_s": "--stall-s",
    "wedge_s": "--wedge-s",
}


def _config(args: argparse.Namespace) -> EmulatorConfig:
    """The emulator configuration of the command line (``ValueError`` if bad)."""
    from hw_io.emulator import EmulatorConfig, FaultInjection

    return EmulatorConfig(
        rig=args.rig,
        rate_hz=args.rate_hz,
        watchdog_periods=args.watchdog_periods,
        x0=None if args.x0 is None else tuple(args.x0),
        seed=args.seed,
        sensors=not args.no_sensors,
        hold_after_disarm=not args.no_hold_after_disarm,
        applied_log=args.log,
        fifo_priority=None if args.no_fifo else args.fifo_priority,
        cpus=None if not args.cpu else frozenset(args.cpu),
        **{
            key: value
            for key in ("heartbeat_interval_s", "host_lost_timeout_s")
            if (value := getattr(args, key)) is not None
        },
        disturbance_amplitude=args.disturbance_amplitude,
        disturbance_omega_rad_s=args.disturbance_omega,
        faults=FaultInjection(
            corrupt_rate=args.corrupt_rate,
            drop_rate=args.drop_rate,
            latency_s=args.latency_s,
            stall_at_s=args.stall_at_s,
            stall_s=args.stall_s,
            disconnect_at_s=args.disconnect_at_s,
            wedge_at_s=args.wedge_at_s,
            wedge_s=args.wedge_s,
        ),
    )
