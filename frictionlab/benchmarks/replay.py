"""Benchmark: building a meshcat replay of a run, ours against meshcat's per-frame API.

Ours: :func:`viz.replay.build_animation` builds each body's position / quaternion / scale
tracks whole, with the quaternions of all frames converted at once in numpy. Peer, in the same
run on the same resampled poses: meshcat's own ``Animation.at_frame(vis, k)[path]
.set_transform(T)`` per frame and body (its ``AnimationFrameVisualizer``, which converts each
matrix with ``transformations.quaternion_from_matrix`` and inserts each key with ``bisect``).
Both lower to the same keyframes (checked here, to 1e-12), which the page then carries; the
msgpack encoding and the page write are timed separately (``--with-export``) because they are
the same code for both.

Reported: median wall time over ``--repeats`` runs per rig and run length, and the ratio
peer / ours.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def _median_s(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), out


def _record(rig: str, duration_s: float) -> Any:
    from viz.replay import RunRecord

    t = np.linspace(0.0, duration_s, int(duration_s * 1000) + 1)
    s, c = np.sin(0.7 * t), np.cos(1.3 * t)
    if rig == "pendulum":
        x = np.column_stack([0.2 * s, 0 * t, 0.3 * c, 0 * t])
    elif rig == "macha":
        x = np.column_stack([1.1 + 0.5 * s, 0.3 * c, 0 * t, 0 * t])
    else:
        x = np.column_stack([0.05 * s, 0 * t, 3.0 * t, 0 * t])
    return RunRecord(rig, t, x, "benchmark")


def _peer_animation(scene: Any, record: Any, fps: float) -> Any:
    """The same animation through meshcat's per-frame ``AnimationFrameVisualizer``."""
    import meshcat.animation
    from meshcat.path import Path as MeshcatPath

    from viz.poses import STRETCHED_BODIES, body_poses, split_scale
    from viz.replay import resample

    times, states = resample(record, fps, 100_000)
    poses = body_poses(record.rig, states, scene.geometry)
    animation = meshcat.animation.Animation(default_framerate=fps)

    class _Root:
        path = MeshcatPath(("meshcat",))

    for body in scene.bodies:
        position, rotation, scale = split_scale(poses[body])
        for k in range(times.size):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = rotation[k], position[k]
            node = animation.at_frame(_Root(), k)[scene.body_path(body)]
            node.set_transform(T)
            if body in STRETCHED_BODIES[record.rig]:
                node.set_property("scale", "vector3", scale[k].tolist())
    return animation


def _keyframes(animation: Any) -> dict[tuple[str, str], np.ndarray]:
    out = {}
    for entry in animation.lower():
        for track in entry["clip"]["tracks"]:
            values = np.array([key["value"] for key in track["keys"]], dtype=float)
            if track["name"] == ".quaternion":
                values *= np.where(values[:, 3:] < 0, -1.0, 1.0)  # q and -q: same rotation
            out[(entry["path"], track["name"])] = values
    return out


def run(
    rigs: list[str], durations_s: list[float], fps: float, repeats: int
) -> list[dict[str, Any]]:
    """Time ours and the peer on every rig × duration; return one row per case."""
    from viz.offline import offline_visualizer
    from viz.replay import build_animation
    from viz.scenes import build_scene

    rows = []
    for rig in rigs:
        scene = build_scene(offline_visualizer(), rig)
        for duration in durations_s:
            record = _record(rig, duration)
            ours_s, ours = _median_s(
                functools.partial(build_animation, scene, record, fps=fps, max_frames=100_000),
                repeats,
            )
            peer_s, peer = _median_s(
                functools.partial(_peer_animation, scene, record, ours.fps), repeats
            )
            a, b = _keyframes(ours.animation), _keyframes(peer)
            worst = (
                max(float(np.abs(a[k] - b[k]).max()) for k in a) if a.keys() == b.keys() else np.inf
            )
            rows.append(
                {
                    "rig": rig,
                    "run_s": duration,
                    "frames": ours.frames,
                    "ours_ms": 1e3 * ours_s,
                    "peer_ms": 1e3 * peer_s,
                    "peer_over_ours": peer_s / ours_s,
                    "max_keyframe_difference": worst,
                }
            )
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table (or JSON with ``--json``). Returns 0, or 1 on mismatch."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench replay", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--rigs", nargs="+", default=["pendulum", "macha", "tora"])
    parser.add_argument(
        "--durations",
        nargs="+",
        type=float,
        default=[10.0, 40.0],
        help="run lengths [s] (default 10 40)",
    )
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = run(args.rigs, args.durations, args.fps, args.repeats)
    if args.json:
        from frictionlab.output import print_json

        print_json({"benchmark": "replay", "fps": args.fps, "repeats": args.repeats, "rows": rows})
    else:
        print(f"replay animation build, median of {args.repeats}, {args.fps:g} fps")
        print(
            f"{'rig':9s} {'run [s]':>8s} {'frames':>7s} {'ours [ms]':>10s} {'meshcat [ms]':>13s} "
            f"{'ratio':>7s} {'max |diff|':>11s}"
        )
        for r in rows:
            print(
                f"{r['rig']:9s} {r['run_s']:8.0f} {r['frames']:7d} {r['ours_ms']:10.2f} "
                f"{r['peer_ms']:13.2f} {r['peer_over_ours']:7.1f} {r['max_keyframe_difference']:11.1e}"
            )
    return 0 if all(r["max_keyframe_difference"] < 1e-12 for r in rows) else 1
