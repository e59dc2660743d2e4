"""Benchmark: tasks per second of a pendulum friction study, 1 worker vs local pool vs Dask.

The study: ``--runs`` (default 1000) Monte-Carlo draws of the cart's Coulomb and break-away
friction, the LQR stabiliser (:func:`controllers.state_feedback.pendulum_lqr`) from a 0.05 rad
initial angle, ``--t-final`` simulated seconds each, the four standard metrics per run. It runs
three times in the same process on the same tasks:

1. one worker — every chunk in this process (the peer every ratio is against);
2. all local workers — a process pool of ``os.cpu_count()`` processes;
3. a 2-worker Dask ``LocalCluster`` (separate worker processes) through the same code path.

With ``--noise`` every run is simulated alone with its own sensor-noise seed; without it chunks
of one design point are simulated as one vectorised batch (``plants.simulate_batch``). Reported:
wall time, tasks/s, speed-up over one worker and scaling efficiency (speed-up / workers), and a
check that all three produced the same metric values.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np


def _spec(runs: int, t_final_s: float, noise: bool) -> Any:
    from frictionlab.study.spec import parse_spec

    return parse_spec(
        {
            "study": {"name": "bench", "rig": "pendulum", "runs": runs, "seed": 11},
            "scenario": {"t_final_s": t_final_s, "x0": [0.05, 0.0, 0.0, 0.0], "noise": noise},
            "parameters": {
                "coulomb_force_n": {"dist": "uniform", "low": 1.0, "high": 3.5},
                "breakaway_force_n": {"dist": "uniform", "low": 3.5, "high": 5.0},
            },
            "controllers": [{"name": "lqr", "kind": "pendulum-lqr"}],
            "metrics": {
                "names": [
                    "limit_cycle_pp_m",
                    "static_error_m",
                    "peak_input",
                    "constraint_violations",
                ]
            },
        }
    )


def _time(spec: Any, tasks: list, **kwargs: Any) -> tuple[float, dict[str, dict]]:
    from frictionlab.study.execute import execute
    from frictionlab.study.runner import run_chunk

    rows: list[dict] = []
    start = time.perf_counter()
    progress = execute(spec, tasks, runner=run_chunk, on_rows=rows.extend, **kwargs)
    wall = time.perf_counter() - start
    if progress.failed:
        raise RuntimeError(f"{progress.failed} benchmark tasks failed: {rows[0].get('error')}")
    return wall, {r["task_id"]: r for r in rows}


def _max_diff(a: dict[str, dict], b: dict[str, dict]) -> float:
    diffs = [abs(a[k]["limit_cycle_pp_m"] - b[k]["limit_cycle_pp_m"]) for k in a]
    return float(max(diffs)) if diffs else 0.0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table, or JSON with ``--json``."""
    parser = argparse.ArgumentParser(prog="bench study", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--t-final", type=float, default=2.0, help="simulated seconds per run")
    parser.add_argument("--noise", action="store_true", help="per-run noise (no batching)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from frictionlab.study.execute import default_chunk_size
    from frictionlab.study.registry import build
    from frictionlab.study.tasks import expand

    spec = _spec(args.runs, args.t_final, args.noise)
    tasks = list(expand(spec))
    build(
        "pendulum", "pendulum-lqr", {}
    )  # design once outside the timings (forked workers inherit it)
    workers = os.cpu_count() or 1
    results: dict[str, Any] = {"runs": args.runs, "t_final_s": args.t_final, "noise": args.noise}

    serial_s, serial = _time(
        spec, tasks, workers=1, chunk_size=default_chunk_size(len(tasks), workers)
    )
    pool_s, pool = _time(spec, tasks, workers=workers)
    dask_s = None
    dask_rows: dict[str, dict] = {}
    try:
        import distributed

        with (
            distributed.LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            client.run(lambda: None)  # workers up before the clock starts
            dask_s, dask_rows = _time(spec, tasks, client=client)
    except ImportError:
        results["dask_skipped"] = "dask.distributed not installed"

    def entry(name: str, wall: float | None, n_workers: int) -> dict[str, Any]:
        if wall is None:
            return {"name": name, "workers": n_workers, "wall_s": None}
        speedup = serial_s / wall
        return {
            "name": name,
            "workers": n_workers,
            "wall_s": wall,
            "tasks_per_s": len(tasks) / wall,
            "speedup_vs_one_worker": speedup,
            "scaling_efficiency": speedup / n_workers,
        }

    results["rows"] = [
        entry("one worker (in process)", serial_s, 1),
        entry(f"local pool ({workers} processes)", pool_s, workers),
        entry("Dask LocalCluster (2 processes)", dask_s, 2),
    ]
    results["max_abs_diff_pool_vs_serial_m"] = _max_diff(serial, pool)
    if dask_rows:
        results["max_abs_diff_dask_vs_serial_m"] = _max_diff(serial, dask_rows)
    results["simulated_s_per_wall_s_one_worker"] = args.runs * args.t_final / serial_s
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(f"pendulum friction study: {args.runs} runs x {args.t_final} s, noise={args.noise}")
    print(
        f"{'executor':<34} {'workers':>7} {'wall s':>8} {'tasks/s':>9} {'speed-up':>9} {'effic.':>7}"
    )
    for r in results["rows"]:
        if r["wall_s"] is None:
            print(f"{r['name']:<34} {r['workers']:>7} {'skipped':>8}")
            continue
        print(
            f"{r['name']:<34} {r['workers']:>7} {r['wall_s']:>8.2f} {r['tasks_per_s']:>9.1f} "
            f"{r['speedup_vs_one_worker']:>9.2f} {r['scaling_efficiency']:>7.2f}"
        )
    print(
        f"max |difference| of limit-cycle metric vs one worker: {np.float64(results['max_abs_diff_pool_vs_serial_m']):.2e} m (pool)"
    )
    return 0
