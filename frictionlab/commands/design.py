"""``frictionlab design``: the largest-weight H∞ design of a rig, printed or saved.

Examples
--------
``frictionlab design pendulum --design combined --method lmi --json``
``frictionlab design pendulum --design tracking --save K_tracking.npz``, then run it with a
config ``{"controller": {"name": "lti", "params": {"design": "K_tracking.npz"}}}``
(:mod:`frictionlab.design_file` describes the file).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

RIGS = ("pendulum",)
DESIGNS = ("tracking", "disturbance", "combined")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``design`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "design",
        help="H∞ design by the largest weight parameter (the pendulum paper's designs)",
        description=(
            "Find the largest weight parameter θ for which ‖T_zw‖∞ ≤ 1 is achievable and "
            "print θ, the certified closed-loop norm and the controller's order."
        ),
    )
    parser.add_argument("rig", choices=RIGS, help="which rig")
    parser.add_argument(
        "--design", choices=DESIGNS, default="combined", help="which of the paper's designs"
    )
    parser.add_argument(
        "--method", choices=("lmi", "riccati"), default="lmi", help="synthesis method"
    )
    parser.add_argument(
        "--rtol", type=float, default=1e-3, help="relative precision of θ (default 1e-3)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--save",
        metavar="FILE",
        type=Path,
        help=(
            "write the continuous K (A, B, C, D, dt = 0, signal names) and the result to .npz; "
            "run it with `frictionlab run` and an lti config whose params give design = FILE"
        ),
    )
    parser.set_defaults(func=run_design)
    return parser


def run_design(args: argparse.Namespace) -> int:
    """Run the search for the requested design and report it; returns the exit code."""
    import numpy as np

    from frictionlab.output import print_json
    from frictionlab.reproductions.pendulum import find_design

    if not 0 < args.rtol < 1:
        raise ValueError(f"--rtol must be in (0, 1); got {args.rtol}")
    if args.save is not None:
        from frictionlab.commands.output_paths import check_output_file

        check_output_file(args.save, "--save")  # before the ~15 s design
    res = find_design(args.design, method=args.method, rtol=args.rtol)
    K = res.controller
    summary = {
        "rig": args.rig,
        "design": args.design,
        "method": args.method,
        "theta": res.theta,
        "theta_infeasible": res.theta_infeasible,
        "theta_design": res.theta_design,
        "closed_loop_norm": res.closed_loop_norm,
        "certified": res.certified,
        "controller_order": None if K is None else int(K.nstates),
        "search_status": res.status.value,
        "search_path": res.path.value,
        "iterations": res.iterations,
        "solve_time_s": float(sum(res.solve_times_s)),
    }
    if args.save is not None:
        if K is None:
            raise ValueError("no controller to save: the search returned no design")
        from frictionlab.design_file import save_design
        from frictionlab.reproductions.pendulum import MEASUREMENTS
        from plants import CartPendulum

        # K is continuous (dt = 0): its inputs are the rig's measurements, its output the
        # rig's input. `run --controller lti` with `design = FILE` discretises it at the loop rate.
        path = save_design(
            args.save,
            K,
            inputs=MEASUREMENTS,
            outputs=CartPendulum().input_names,
            rig=args.rig,
            meta={
                "theta": float(res.theta_design if res.theta_design is not None else np.nan),
                "closed_loop_norm": float(
                    res.closed_loop_norm if res.closed_loop_norm is not None else np.nan
                ),
                "design": args.design,
                "method": args.method,
            },
        )
        summary["saved"] = str(path)
    if args.json:
        print_json(summary)
    else:
        width = max(len(k) for k in summary)
        for key, value in summary.items():
            shown = f"{value:.6g}" if isinstance(value, float) else value
            print(f"{key:<{width}}  {shown}")
    return 0 if res.certified else 1
