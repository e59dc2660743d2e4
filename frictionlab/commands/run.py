"""``frictionlab run``: a named controller against a rig (or the emulator) over a serial link.

Examples
--------
``frictionlab run pendulum --port /dev/pts/7 --controller pendulum-lqg --duration-s 10``
``frictionlab run pendulum --port /dev/ttyUSB0 --config lqg.toml --log run.fllog --json``
``frictionlab run --list-controllers``
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hw_io.runner import RunOptions

RIGS = ("pendulum", "macha", "tora")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``run`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "run",
        help="run a controller in real time on a rig port (or the emulator's pty)",
        description=(
            "Handshake, arm, and run the control loop at fixed deadlines; any fault, silence, "
            "bad command or Ctrl-C zeroes the actuators, disarms and stops. Prints a summary."
        ),
    )
    parser.add_argument("rig", nargs="?", choices=RIGS, help="which rig")
    parser.add_argument("--port", metavar="URL", help="port path or pyserial URL")
    parser.add_argument("--controller", metavar="NAME", help="registered controller name")
    parser.add_argument("--config", metavar="FILE", help="controller config (TOML or JSON)")
    parser.add_argument("--rate-hz", type=float, default=None, help="loop rate [Hz]")
    parser.add_argument("--duration-s", type=float, default=10.0, help="run length [s]")
    parser.add_argument("--log", metavar="FILE", help="run log written as the run goes")
    parser.add_argument(
        "--silence-timeout-s", type=float, default=None, help="stop if the rig is silent [s]"
    )
    parser.add_argument(
        "--out-of-range", choices=("stop", "clip"), default="stop", help="command range policy"
    )
    parser.add_argument("--fifo-priority", type=int, default=50, help="SCHED_FIFO priority")
    parser.add_argument("--no-fifo", action="store_true", help="normal scheduler")
    parser.add_argument("--cpu", type=int, action="append", help="pin to this CPU (repeatable)")
    parser.add_argument(
        "--no-mlock", action="store_true", help="do not lock the process memory (mlockall)"
    )
    parser.add_argument(
        "--warmup-steps",
        type=int,
        default=10,
        help="controller steps on a disarmed sample before arming, then a reset (0: none)",
    )
    parser.add_argument("--list-controllers", action="store_true", help="list and exit")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(func=run_rig)
    return parser


def run_rig(args: argparse.Namespace) -> int:
    """Run the loop; exit code 0 if it completed, 1 after a safety stop."""
    from frictionlab.controller_registry import (
        REGISTRY,
        ControllerConfig,
        available_controllers,
        build_controller,
        load_controller_config,
    )
    from frictionlab.output import print_json
    from hw_io.runner import StopReason, run

    if args.list_controllers:
        for name in available_controllers(args.rig):
            spec = REGISTRY[name]
            print(f"{name:<20} {spec.rig or 'any':<9} {spec.description}")
        return 0
    if args.rig is None or args.port is None:
        raise ValueError("rig and --port are required (or use --list-controllers)")
    if args.config:
        chosen = load_controller_config(args.config)
        if args.controller and args.controller != chosen.name:
            raise ValueError(
                f"--controller {args.controller!r} disagrees with {args.config}'s {chosen.name!r}"
            )
    elif args.controller:
        chosen = ControllerConfig(args.controller)
    else:
        raise ValueError("--controller NAME or --config FILE is required")
    rate_hz = next(r for r in (args.rate_hz, chosen.rate_hz, 500.0) if r is not None)
    if not (isinstance(rate_hz, int | float) and not isinstance(rate_hz, bool)) or not (
        math.isfinite(rate_hz) and rate_hz > 0
    ):
        raise ValueError(f"--rate-hz: expected a finite rate > 0 Hz; got {rate_hz!r}")
    try:  # before the controller is built (an MPC set-up can take seconds)
        options = _run_options(args, rate_hz, chosen)
    except ValueError as exc:
        # RunOptions names its field; the user typed the option.
        field = str(exc).split(" ", 1)[0]
        raise ValueError(
            f"{_OPTION_OF[field]}: {exc}" if field in _OPTION_OF else str(exc)
        ) from exc
    controller = build_controller(
        chosen.name,
        sample_time_s=1.0 / rate_hz,
        params=chosen.params,
        rig=args.rig,
        source=chosen.source,
    )
    summary = run(controller, args.port, options)
    if args.json:
        print_json(summary.to_dict())
    else:
        keys = (
            "samples", "deadline_misses", "lateness_p50_us", "lateness_p99_us", "crc_errors",
            "resyncs", "seq_gaps", "faults", "stop_reason", "stop_detail",
        )  # fmt: skip
        d = summary.to_dict()
        for key in keys:
            print(f"{key:>16}: {d[key]}")
        rt = d["realtime"]
        cpus = "any" if rt["affinity"] is None else ",".join(map(str, rt["affinity"]))
        print(
            f"{'realtime':>16}: fifo={rt['fifo']} memory_locked={rt['memory_locked']} "
            f"gc_frozen={rt['gc_frozen']} cpus={cpus}"
        )
        for note in rt["notes"]:
            print(f"{'note':>16}: {note}")
    return 0 if summary.stop_reason is StopReason.COMPLETED else 1


#: RunOptions fields set from the command line, and their options.
_OPTION_OF = {
    "duration_s": "--duration-s",
    "rate_hz": "--rate-hz",
    "silence_timeout_s": "--silence-timeout-s",
    "warmup_steps": "--warmup-steps",
}


def _run_options(args: argparse.Namespace, rate_hz: float, chosen: Any) -> RunOptions:
    """The :class:`hw_io.runner.RunOptions` of the command line (``ValueError`` if bad)."""
    from hw_io.realtime import RealtimeSettings
    from hw_io.runner import OutOfRange, RunOptions

    return RunOptions(
        duration_s=args.duration_s,
        rate_hz=rate_hz,
        silence_timeout_s=args.silence_timeout_s,
        out_of_range=OutOfRange(args.out_of_range),
        realtime=RealtimeSettings(
            fifo_priority=None if args.no_fifo else args.fifo_priority,
            cpus=None if not args.cpu else frozenset(args.cpu),
            lock_memory=not args.no_mlock,
        ),
        expected_rig=args.rig,
        log_path=args.log,
        warmup_steps=args.warmup_steps,
        config={
            "controller_name": chosen.name,
            "params": dict(chosen.params),
            "source": chosen.source,
        },
    )
