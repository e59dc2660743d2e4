"""Benchmark: explicit MPC on the pendulum, offline time, regions, evaluation time, accuracy.

The pendulum linearisation (``plants.CartPendulum``, voltage input, 100 Hz ZOH) with
|u| ≤ 10 V and cart-position tracking; the mp-QP parameter is θ = (x, r) over the box
|α| ≤ 0.25 rad, |α̇| ≤ 1.5 rad/s, |x| ≤ 0.45 m, |ẋ| ≤ 1 m/s, |r| ≤ 0.3 m. Measured in the same
run on the same random states (a closed-loop-like sequence, so that consecutive states are
near each other as in a real loop, and independent random states, the worst case for the
previous-region shortcut): ``ExplicitMPC.step`` (compiled point location), the same table
through the NumPy point location (``compiled=False``: previous region, then one stacked
matrix-vector product, as before the compiled path), the bare exhaustive search (every
half-space of every region, then the law; no ``step`` overhead) and ``OnlineMPC.step``
(real-time OSQP settings) wall-clock times, and ``max |u_explicit − u_online|`` against
OnlineMPC with tight OSQP tolerances and polishing. ``offline_s`` is the mp-QP exploration;
the kernels' compile/cache-load time is ``warm_up_s``, apart.

``build_total_s`` adds the table's bounding boxes (grid, for ≥ 64 regions) and the warm-up.
``--reach`` (:func:`reach`) adds hard bounds |α| ≤ 0.25 rad, |x| ≤ 0.45 m and reports regions
and offline time for N = 1, 2, … until one exploration exceeds the budget (default 60 s),
each table checked against the exact QP (DAQP) on random parameters.
"""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

import numpy as np

from frictionlab.benchmarks.mpc import pendulum_model

if TYPE_CHECKING:
    from mpc import ExplicitMPC

BOX_LO = np.array([-0.25, -1.5, -0.45, -1.0])
BOX_HI = np.array([0.25, 1.5, 0.45, 1.0])


def run(
    *, horizon: int = 10, samples: int = 2000, seed: int = 0, state_bounds: bool = False
) -> dict:
    """Build the explicit law and measure it; returns the JSON-ready result.

    ``state_bounds`` adds hard bounds |α| ≤ 0.25 rad, |x| ≤ 0.45 m (many more regions: use a
    short horizon, e.g. 5); the accuracy check then uses only states where both laws are
    feasible.
    """
    from mpc import ExplicitMPC, OnlineMPC, OSQPSettings, SolveStatus

    sysd, Q, R, common = _problem(state_bounds)
    t0 = time.perf_counter()
    empc = _build(horizon, state_bounds)
    build_total_s = time.perf_counter() - t0
    offline_s = empc.offline_s
    t = empc.table
    warm_up_s = t.warm_up()
    numpy_empc = ExplicitMPC(
        empc.spec,
        A=t.A,
        b=t.b,
        starts=t.starts,
        K=t.K,
        k=t.k,
        theta_min=empc.theta_min,
        theta_max=empc.theta_max,
        offline_s=offline_s,
        exploration_status=empc.exploration_status,
        compiled=False,
    )
    # The accuracy peer: the sparse QP (states as variables), independent of the condensed
    # form the table was built from; OSQP at tight tolerances with polishing.
    tight = OnlineMPC(
        sysd, horizon, Q, R, settings=OSQPSettings.tight(), formulation="sparse", **common
    )
    online = OnlineMPC(sysd, horizon, Q, R, **common)
    rng = np.random.default_rng(seed)
    # Closed-loop-like sequence: a slow random walk of the state inside the box, with the
    # reference changed every 500 samples (a setpoint schedule).
    walk = np.empty((samples, 5))
    z = np.zeros(5)
    lo5, hi5 = np.append(BOX_LO, -0.3), np.append(BOX_HI, 0.3)
    for i in range(samples):
        z[:4] = np.clip(z[:4] + rng.normal(0.0, 0.01, 4) * (BOX_HI - BOX_LO), BOX_LO, BOX_HI)
        if i % 500 == 0:
            z[4] = rng.uniform(-0.3, 0.3)
        walk[i] = z
    independent = rng.uniform(lo5, hi5, size=(samples, 5))
    results: dict[str, float] = {}
    max_diff = 0.0
    for label, thetas in (("walk", walk), ("random", independent)):
        empc.reset()
        numpy_empc.reset()
        online.reset()
        times: dict[str, list[float]] = {"eval": [], "numpy": [], "exhaustive": [], "online": []}
        for th in thetas:
            x, r = th[:4], th[4:]
            s = time.perf_counter()
            empc.step(x, r)
            times["eval"].append(time.perf_counter() - s)
            s = time.perf_counter()
            numpy_empc.step(x, r)
            times["numpy"].append(time.perf_counter() - s)
            s = time.perf_counter()
            region = t.locate_exhaustive(th)
            t.law(region, th)
            times["exhaustive"].append(time.perf_counter() - s)
            s = time.perf_counter()
            online.step(x, r, u_prev=[0.0])
            times["online"].append(time.perf_counter() - s)
        for name, values in times.items():
            results[f"{name}_{label}_median_us"] = float(np.median(values) * 1e6)
            results[f"{name}_{label}_p99_us"] = float(np.percentile(values, 99) * 1e6)
    compared = 0
    for th in independent[:200]:
        sol_e = empc.solve(th[:4], th[4:])
        sol_t = tight.solve(th[:4], th[4:])
        if sol_e.status is SolveStatus.OPTIMAL and sol_t.status is SolveStatus.OPTIMAL:
            max_diff = max(max_diff, float(np.max(np.abs(sol_e.u - sol_t.u))))
            compared += 1
    return {
        "benchmark": "empc",
        "horizon": horizon,
        "regions": empc.n_regions,
        "exploration_status": empc.exploration_status.value,
        "offline_s": offline_s,
        "build_total_s": build_total_s,
        "warm_up_s": warm_up_s,
        "grid": t.grid is not None,
        "compiled": t.compiled,
        "eval_median_us": results["eval_walk_median_us"],
        "eval_p99_us": results["eval_walk_p99_us"],
        "eval_random_median_us": results["eval_random_median_us"],
        "eval_random_p99_us": results["eval_random_p99_us"],
        "numpy_step_median_us": results["numpy_walk_median_us"],
        "numpy_step_p99_us": results["numpy_walk_p99_us"],
        "numpy_step_random_median_us": results["numpy_random_median_us"],
        "exhaustive_median_us": results["exhaustive_walk_median_us"],
        "exhaustive_p99_us": results["exhaustive_walk_p99_us"],
        "exhaustive_random_median_us": results["exhaustive_random_median_us"],
        "online_osqp_median_us": results["online_walk_median_us"],
        "speedup_vs_numpy_step": results["numpy_walk_median_us"] / results["eval_walk_median_us"],
        "speedup_vs_exhaustive": results["exhaustive_walk_median_us"]
        / results["eval_walk_median_us"],
        "speedup_vs_online": results["online_walk_median_us"] / results["eval_walk_median_us"],
        "max_abs_diff_vs_online": max_diff,
        "diff_samples": compared,
        "state_bounds": state_bounds,
        "samples": samples,
        "goal": "evaluation ≤ 10 µs median; max |Δu| ≤ 1e-6",
    }


def _table(res: dict) -> str:
    return "\n".join(
        [
            f"Explicit MPC, pendulum, N = {res['horizon']}"
            f"{' with hard state bounds' if res['state_bounds'] else ''}: {res['regions']} regions "
            f"({res['exploration_status']}), offline {res['offline_s']:.1f} s",
            f"{'evaluation':44s} {'median µs':>10s} {'p99 µs':>8s} {'random median µs':>17s}",
            _row(
                "ExplicitMPC.step (compiled)",
                res,
                "eval_median_us",
                "eval_p99_us",
                "eval_random_median_us",
            ),
            _row(
                "ExplicitMPC.step (NumPy, peer)",
                res,
                "numpy_step_median_us",
                "numpy_step_p99_us",
                "numpy_step_random_median_us",
            ),
            _row(
                "exhaustive search + law (peer)",
                res,
                "exhaustive_median_us",
                "exhaustive_p99_us",
                "exhaustive_random_median_us",
            ),
            f"{'OnlineMPC.step (OSQP, peer)':44s} {res['online_osqp_median_us']:10.1f}",
            f"speed-up: {res['speedup_vs_numpy_step']:.1f}× vs NumPy step, "
            f"{res['speedup_vs_exhaustive']:.1f}× vs exhaustive, "
            f"{res['speedup_vs_online']:.1f}× vs online; max |u_explicit − u_online| "
            f"= {res['max_abs_diff_vs_online']:.2e} on {res['diff_samples']} random states",
            f"goal: {res['goal']}",
        ]
    )


def _problem(state_bounds: bool) -> tuple[object, np.ndarray, np.ndarray, dict]:
    """Model, weights and bounds of the benchmark problem (see the module docstring)."""
    _, sysd = pendulum_model()
    Q = np.diag([10.0, 0.1, 20.0, 0.1])
    R = np.array([[0.05]])
    common: dict = dict(u_min=-10.0, u_max=10.0, tracked_outputs=[1], control_inputs=[0])
    if state_bounds:
        common.update(
            x_min=[-0.25, -np.inf, -0.45, -np.inf],
            x_max=[0.25, np.inf, 0.45, np.inf],
            state_constraints="hard",
        )
    return sysd, Q, R, common


def _build(horizon: int, state_bounds: bool, max_regions: int = 20_000) -> ExplicitMPC:
    from mpc import ExplicitMPC

    sysd, Q, R, common = _problem(state_bounds)
    return ExplicitMPC.build(
        sysd,
        horizon,
        Q,
        R,
        x_explore_min=BOX_LO,
        x_explore_max=BOX_HI,
        reference_min=[-0.3],
        reference_max=[0.3],
        max_regions=max_regions,
        **common,
    )


def reach(
    *, max_horizon: int = 8, budget_s: float = 60.0, samples: int = 500, seed: int = 0
) -> dict:
    """Offline reach with hard state bounds: regions and offline time for N = 1, 2, ….

    Stops after the first horizon whose exploration took longer than ``budget_s`` [s] (or at
    ``max_horizon``). Each table is checked against the exact QP (DAQP) on ``samples`` random
    parameters of the box: the feasible ones must all be covered (``uncovered``) and the law
    must match (``max_abs_diff_vs_daqp``).
    """
    import daqp

    from mpc.point_location import RegionTable

    # Import numba and load the kernels before timing (not part of any N's table build).
    square = np.vstack([np.eye(2), -np.eye(2)])
    RegionTable(square, np.ones(4), [0], np.zeros((1, 1, 2)), np.zeros((1, 1))).warm_up()
    rows = []
    rng = np.random.default_rng(seed)
    lo, hi = np.append(BOX_LO, -0.3), np.append(BOX_HI, 0.3)
    for horizon in range(1, max_horizon + 1):
        t0 = time.perf_counter()
        empc = _build(horizon, True)
        build_total_s = time.perf_counter() - t0
        cqp, table = empc.condensed, empc.table
        feasible = uncovered = 0
        max_diff = 0.0
        for theta in rng.uniform(lo, hi, size=(samples, lo.size)):
            b = cqp.w + cqp.S @ theta
            U, _, flag, _ = daqp.solve(cqp.H, cqp.F @ theta, cqp.G, b, np.full(b.size, -1e30))
            if flag != 1:
                continue
            feasible += 1
            region = table.locate(theta)
            if region < 0:
                uncovered += 1
            else:
                diff = np.max(np.abs(table.law(region, theta) - np.asarray(U)[: empc.n_u]))
                max_diff = max(max_diff, float(diff))
        rows.append(
            {
                "horizon": horizon,
                "regions": empc.n_regions,
                "exploration_status": empc.exploration_status.value,
                "offline_s": empc.offline_s,
                "build_total_s": build_total_s,
                "feasible_samples": feasible,
                "uncovered": uncovered,
                "max_abs_diff_vs_daqp": max_diff,
            }
        )
        if empc.offline_s > budget_s:
            break
    return {
        "benchmark": "empc_reach",
        "state_bounds": "hard |α| ≤ 0.25 rad, |x| ≤ 0.45 m",
        "budget_s": budget_s,
        "rows": rows,
    }


def _reach_table(res: dict) -> str:
    lines = [
        f"Explicit MPC reach, pendulum with {res['state_bounds']} (budget {res['budget_s']} s)",
        f"{'N':>3s} {'regions':>8s} {'offline s':>10s} {'+ table s':>10s} {'status':>18s} "
        f"{'uncovered':>10s} "
        f"{'max |Δu| vs DAQP':>17s}",
    ]
    for r in res["rows"]:
        lines.append(
            f"{r['horizon']:3d} {r['regions']:8d} {r['offline_s']:10.1f} "
            f"{r['build_total_s'] - r['offline_s']:10.1f} "
            f"{r['exploration_status']:>18s} {r['uncovered']:4d}/{r['feasible_samples']:<5d} "
            f"{r['max_abs_diff_vs_daqp']:17.1e}"
        )
    return "\n".join(lines)


def _row(label: str, res: dict, median: str, p99: str, random: str) -> str:
    return f"{label:44s} {res[median]:10.1f} {res[p99]:8.1f} {res[random]:17.1f}"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``frictionlab bench empc [--json] [--horizon N] [--reach]``."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench empc", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--state-bounds", action="store_true", help="add hard angle/track bounds (use N ≤ 6)"
    )
    parser.add_argument(
        "--reach",
        action="store_true",
        help="with hard state bounds: regions and offline time for N = 1, 2, … (see --budget-s)",
    )
    parser.add_argument("--max-horizon", type=int, default=8, help="last N of --reach")
    parser.add_argument(
        "--budget-s", type=float, default=60.0, help="--reach stops after an N slower than this"
    )
    args = parser.parse_args(argv)
    if args.reach:
        res = reach(max_horizon=args.max_horizon, budget_s=args.budget_s, seed=args.seed)
        text = _reach_table(res)
    else:
        res = run(
            horizon=args.horizon,
            samples=args.samples,
            seed=args.seed,
            state_bounds=args.state_bounds,
        )
        text = _table(res)
    if args.json:
        from frictionlab.output import print_json

        print_json(res)
    else:
        print(text)
    return 0
