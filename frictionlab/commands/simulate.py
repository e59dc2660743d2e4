"""``frictionlab simulate``: run a rig's nonlinear simulation and print a summary.

The pendulum runs under the LQR stabiliser (:func:`controllers.state_feedback.pendulum_lqr`)
from a small initial angle; MACHA runs open loop with the drive force that holds the beam at
the initial state; the TORA runs open loop with no arm torque.

Examples
--------
``frictionlab simulate pendulum --t-final 10 --json``
``frictionlab simulate tora --variant hbridge --x0 0.03 0 0 0 0 0 --t-final 5``
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

RIGS = ("pendulum", "macha", "tora")

#: The pendulum starts 3 degrees from upright, at rest.
PENDULUM_X0 = (0.05, 0.0, 0.0, 0.0)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``simulate`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "simulate",
        help="simulate a rig (pendulum under LQR, MACHA and TORA open loop)",
        description=(
            "Run a rig's nonlinear model with exact stick-slip friction and print the final "
            "state, peak values, stick-slip events and (pendulum) the limit cycle peak to peak."
        ),
    )
    parser.add_argument("rig", choices=RIGS, help="which rig")
    parser.add_argument("--t-final", type=float, default=10.0, help="duration [s] (default 10)")
    parser.add_argument("--x0", type=float, nargs="+", help="initial state (SI units)")
    parser.add_argument("--dt", type=float, default=1e-3, help="physics step [s] (default 1e-3)")
    parser.add_argument("--sample-time", type=float, default=0.01, help="controller period [s]")
    parser.add_argument("--seed", type=int, default=None, help="seed of the sensor noise")
    parser.add_argument(
        "--sensors", choices=("ideal", "default"), default="ideal", help="sensor models"
    )
    parser.add_argument("--variant", choices=("ideal", "hbridge"), default="ideal", help="TORA")
    parser.add_argument(
        "--arm-encoder",
        choices=("arm", "motor"),
        default="arm",
        help="TORA hbridge: measure the arm angle or the motor-side angle (before the backlash)",
    )
    parser.add_argument("--no-friction", action="store_true", help="remove all friction")
    parser.add_argument(
        "--end-stops",
        action="store_true",
        help="hard end stops at the track / beam / travel ends (inelastic impacts)",
    )
    parser.add_argument(
        "--restitution",
        type=float,
        default=None,
        help="coefficient of restitution of the end stops (default plants.end_stops value)",
    )
    parser.add_argument("--save", metavar="FILE", type=Path, help="write the trajectory (.npz)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.set_defaults(func=run_simulate)
    return parser


def _setup(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    import plants
    from controllers.state_feedback import pendulum_lqr

    kwargs: dict[str, Any] = (
        {"variant": args.variant, "arm_encoder": args.arm_encoder} if args.rig == "tora" else {}
    )
    rig = plants.get_rig(args.rig, **kwargs)
    if args.x0 is not None:
        x0 = args.x0
    elif args.rig == "pendulum":
        x0 = PENDULUM_X0
    elif args.rig == "tora":
        x0 = [0.03] + [0.0] * (rig.n_states - 1)
    else:
        x0 = rig.default_x0.tolist()
    if len(x0) != rig.n_states:
        raise ValueError(f"--x0 must have {rig.n_states} values {rig.state_names}; got {len(x0)}")
    controller: Any
    if args.rig == "pendulum":
        controller = pendulum_lqr(rig, sample_time=args.sample_time).controller
    elif isinstance(rig, plants.Macha):
        controller = plants.OpenLoop([rig.holding_force(x0)], args.sample_time)
    else:
        controller = plants.OpenLoop([0.0], args.sample_time)
    return rig, controller, x0


def summarize(traj: Any, rig: Any) -> dict[str, Any]:
    """The printed summary of a run: final state, peaks, events, limit cycle.

    For the pendulum, ``limit_cycle_peak_to_peak`` holds max − min of the cart position
    ``x_m`` [m] and the angle ``alpha_rad`` [rad] over the second half of the run
    (``window_s`` [s]): the same measure as the pendulum reproduction's ``limit_cycle_mm``.
    """
    import numpy as np

    from plants.events import EventKind

    names = list(rig.state_names)
    summary: dict[str, Any] = {
        "rig": rig.name,
        "t_final_s": float(traj.t[-1]),
        "samples": len(traj),
        "final_state": dict(zip(names, traj.x[-1].tolist(), strict=True)),
        "peak_abs": dict(zip(names, np.abs(traj.x).max(axis=0).tolist(), strict=True)),
        "peak_abs_input": float(np.abs(traj.u).max()),
        "events": {k.value: sum(e.kind is k for e in traj.events) for k in EventKind},
        "soft_limits_exceeded": {
            name: bool(
                np.any((traj.x[:, names.index(name)] < lo) | (traj.x[:, names.index(name)] > hi))
            )
            for name, (lo, hi) in rig.state_limits.items()
        },
    }
    if rig.name == "pendulum":
        half = traj.t >= traj.t[-1] / 2
        # Peak to peak (max - min), the measure of the pendulum reproduction's limit_cycle_mm.
        summary["limit_cycle_peak_to_peak"] = {
            "x_m": float(np.ptp(traj.x[half, 2])),
            "alpha_rad": float(np.ptp(traj.x[half, 0])),
            "window_s": [float(traj.t[half][0]), float(traj.t[-1])],
        }
    return summary


def _end_stops(args: argparse.Namespace, rig: Any) -> Any:
    """False, or the rig's stops with the requested restitution."""
    from plants.end_stops import DEFAULT_RESTITUTION, rig_end_stops

    if args.restitution is not None and not args.end_stops:
        raise ValueError("--restitution needs --end-stops")
    if not args.end_stops:
        return False
    e = DEFAULT_RESTITUTION if args.restitution is None else args.restitution
    return rig_end_stops(rig, e)


def _check_arguments(args: argparse.Namespace) -> None:
    """Reject bad ``--t-final`` / ``--sample-time`` / ``--seed`` / ``--save`` before any work."""
    import math

    if not (math.isfinite(args.t_final) and args.t_final > 0):
        raise ValueError(f"--t-final must be a finite duration > 0 s; got {args.t_final!r}")
    if not (math.isfinite(args.sample_time) and args.sample_time > 0):
        raise ValueError(
            f"--sample-time must be a finite controller period > 0 s; got {args.sample_time!r}"
        )
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0 (or omitted); got {args.seed}")
    if args.save is not None:
        from frictionlab.commands.output_paths import check_output_file

        check_output_file(args.save, "--save")


def run_simulate(args: argparse.Namespace) -> int:
    """Simulate and print the summary; returns the exit code."""
    import plants
    from frictionlab.output import print_json

    _check_arguments(args)
    rig, controller, x0 = _setup(args)
    traj = plants.simulate(
        rig,
        controller,
        args.t_final,
        x0=x0,
        dt=args.dt,
        sensors=args.sensors,
        seed=args.seed,
        friction=not args.no_friction,
        end_stops=_end_stops(args, rig),
    )
    summary = summarize(traj, rig)
    if args.save:
        summary["saved"] = str(traj.save(args.save))
    if args.json:
        print_json(summary)
        return 0
    print(f"{rig.name}: {summary['samples']} samples to t = {summary['t_final_s']:g} s")
    print(f"{'state':<12}{'final':>14}{'peak |.|':>14}")
    for name in rig.state_names:
        print(f"{name:<12}{summary['final_state'][name]:>14.6g}{summary['peak_abs'][name]:>14.6g}")
    print(f"peak |input|: {summary['peak_abs_input']:.6g}")
    ev = summary["events"]
    print(f"events: {ev['stick']} stick, {ev['slip']} slip, {ev['reversal']} reversal")
    exceeded = [k for k, v in summary["soft_limits_exceeded"].items() if v]
    print(f"soft limits exceeded: {', '.join(exceeded) if exceeded else 'none'}")
    if "limit_cycle_peak_to_peak" in summary:
        lc = summary["limit_cycle_peak_to_peak"]
        print(
            f"limit cycle (second half, peak to peak): x {lc['x_m'] * 1e3:.3g} mm, "
            f"alpha {lc['alpha_rad'] * 1e3:.3g} mrad"
        )
    if args.save:
        print(f"saved {summary['saved']}")
    return 0
