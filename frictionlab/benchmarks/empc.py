"""Benchmark: explicit MPC on the pendulum, offline time, regions, evaluation time, accuracy.

The pendulum linearisation (``plants.CartPendulum``, voltage input, 100 Hz ZOH) with
|u| ≤ 10 V and cart-position tracking; the mp-QP parameter is θ = (x, r) over the box
|α| ≤ 0.25 rad, |α̇| ≤ 1.5 rad/s, |x| ≤ 0.45 m, |ẋ| ≤ 1 m/s, |r| ≤ 0.3 m. Measured in the same
run on the same random states (a closed-loop-like sequence, so that consecutive states are
near each other as in a real loop, and independent random states, the worst case for the
previous-region shortcut): ``ExplicitMPC.step`` and ``OnlineMPC.step`` (real-time OSQP
settings) wall-clock times, and ``max |u_explicit − u_online|`` against OnlineMPC with tight
OSQP tolerances and polishing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from frictionlab.benchmarks.mpc import pendulum_model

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
    t0 = time.perf_counter()
    empc = ExplicitMPC.build(
        sysd,
        horizon,
        Q,
        R,
        x_explore_min=BOX_LO,
        x_explore_max=BOX_HI,
        reference_min=[-0.3],
        reference_max=[0.3],
        **common,
    )
    offline_s = time.perf_counter() - t0
    tight = OnlineMPC(sysd, horizon, Q, R, settings=OSQPSettings.tight(), **common)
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
        online.reset()
        t_e, t_o = [], []
        for th in thetas:
            x, r = th[:4], th[4:]
            s = time.perf_counter()
            empc.step(x, r)
            t_e.append(time.perf_counter() - s)
            s = time.perf_counter()
            online.step(x, r, u_prev=[0.0])
            t_o.append(time.perf_counter() - s)
        results[f"eval_{label}_median_us"] = float(np.median(t_e) * 1e6)
        results[f"eval_{label}_p99_us"] = float(np.percentile(t_e, 99) * 1e6)
        results[f"online_{label}_median_us"] = float(np.median(t_o) * 1e6)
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
        "eval_median_us": results["eval_walk_median_us"],
        "eval_p99_us": results["eval_walk_p99_us"],
        "eval_random_median_us": results["eval_random_median_us"],
        "online_osqp_median_us": results["online_walk_median_us"],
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
            f"{'evaluation':40s} {'median µs':>10s}",
            f"{'ExplicitMPC.step, closed-loop-like':40s} {res['eval_median_us']:10.1f}",
            f"{'ExplicitMPC.step, independent random':40s} {res['eval_random_median_us']:10.1f}",
            f"{'OnlineMPC.step (OSQP, peer)':40s} {res['online_osqp_median_us']:10.1f}",
            f"speed-up vs online: {res['speedup_vs_online']:.1f}×; max |u_explicit − u_online| "
            f"= {res['max_abs_diff_vs_online']:.2e} on {res['diff_samples']} random states",
            f"goal: {res['goal']}",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``frictionlab bench empc [--json] [--horizon N]``."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench empc", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--state-bounds", action="store_true", help="add hard angle/track bounds (use N ≈ 5)"
    )
    args = parser.parse_args(argv)
    res = run(
        horizon=args.horizon, samples=args.samples, seed=args.seed, state_bounds=args.state_bounds
    )
    if args.json:
        from frictionlab.output import print_json

        print_json(res)
    else:
        print(_table(res))
    return 0
