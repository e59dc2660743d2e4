"""``frictionlab view``: replay a run log (simulated or from the rig) in meshcat.

Examples
--------
``frictionlab view run.fllog --html replay.html``   a self-contained page, no server needed
``frictionlab view traj.npz``                       live in the browser until Ctrl-C
``frictionlab view run.fllog --follow``             watch a run log while a rig run writes it
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``view`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "view",
        help="replay a run log or saved trajectory in meshcat (browser or static HTML)",
        description=(
            "Replay a run log (hw_io run log of a rig run or simulation, or a saved "
            "plants.Trajectory .npz) as a meshcat animation. With --html, write a "
            "self-contained page; otherwise start a meshcat server, print its URL and serve "
            "until Ctrl-C (or --duration)."
        ),
    )
    parser.add_argument("log", type=Path, help="run log or trajectory file")
    parser.add_argument("--html", metavar="OUT", type=Path, help="write a static HTML replay")
    parser.add_argument(
        "--rig", choices=("pendulum", "macha", "tora"), help="rig (default: from the log)"
    )
    parser.add_argument("--fps", type=float, default=30.0, help="animation frame rate (30)")
    parser.add_argument(
        "--follow",
        action="store_true",
        help="show a run log live while it is being written (e.g. by 'frictionlab run')",
    )
    parser.add_argument(
        "--idle-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="with --follow: stop after S seconds without new rows (default 30)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="serve the live view for S seconds, then stop (default: until Ctrl-C)",
    )
    parser.set_defaults(func=run_view)
    return parser


def run_view(args: argparse.Namespace) -> int:
    """Run the command; 0 on success, 1 if the meshcat server fails."""
    from viz.errors import MeshcatServerError
    from viz.replay import export_replay_html, load_run, replay

    if args.html is not None:
        from frictionlab.commands.output_paths import check_output_file

        check_output_file(args.html, "--html")
    if args.follow:
        return _follow(args)
    record = load_run(args.log, rig=args.rig)
    print(f"{args.log}: {record.rig}, {record.t.size} samples, {record.duration_s:.2f} s")
    if args.html is not None:
        out = export_replay_html(record, args.html, fps=args.fps)
        print(f"replay written to {out}")
        return 0
    from viz.server import MeshcatServer

    try:
        with MeshcatServer() as server:
            anim = replay(server.visualizer(), record, fps=args.fps, repetitions=1000)
            print(
                f"open {server.web_url} ({anim.frames} frames at {anim.fps:.0f} fps); "
                "Ctrl-C to stop",
                flush=True,
            )
            deadline = None if args.duration is None else time.monotonic() + args.duration
            while deadline is None or time.monotonic() < deadline:
                time.sleep(0.2)
    except MeshcatServerError as exc:
        print(f"frictionlab view: {exc}", file=sys.stderr)
        return 1
    return 0


def _follow(args: argparse.Namespace) -> int:
    from viz.errors import MeshcatServerError
    from viz.follow import follow_run_log, log_rig
    from viz.live import LiveView

    rig = log_rig(args.log, rig=args.rig, timeout_s=max(args.idle_timeout, 0.1))
    try:
        with LiveView(rig, display_rate_hz=min(args.fps, 60.0)) as view:
            print(f"following {args.log} ({rig}); open {view.web_url}; Ctrl-C to stop", flush=True)
            result = follow_run_log(args.log, view, rig=rig, idle_timeout_s=args.idle_timeout)
    except MeshcatServerError as exc:
        print(f"frictionlab view: {exc}", file=sys.stderr)
        return 1
    print(f"{result.status.value}: {result.rows_read} rows, last t = {result.last_t_s:.3f} s")
    return 0
