"""Benchmark: online MPC step time on the pendulum, N = 50, against two peers in the same run.

The loop: the cart–pendulum linearisation (``plants.CartPendulum``, voltage input) discretised
at 100 Hz, ``OnlineMPC`` with N = 50, |u| ≤ 10 V, tracking a cart square wave (±0.1 m, 5 s
period) with small process noise, ≥ 2000 closed-loop steps on the linear model. Timed: the
whole ``step()`` call in the Python loop (wall clock), as a real-time loop sees it.

Peers, solving the *same* QP (input bounds only, so that all three solve the identical problem):

* naive cvxpy: rebuild the cvxpy problem every step and solve it with OSQP through cvxpy, as
  people write it first; measured on fewer steps (``--naive-steps``, default 50) because it is
  slow, on the same states;
* DAQP: the condensed dense QP (:func:`mpc.condense`) solved by ``daqp.solve`` each step
  (dual active set; it sets up its factorisation on each call).

Further OSQP rows: the same problem in the condensed formulation (``formulation="condensed"``,
inputs only), and the sparse one with soft state bounds (|α| ≤ 15°, |x| ≤ 0.45 m) added.
Reported: medians, p99 and max in µs, iteration median, and ratios.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np


def pendulum_model(dt: float = 0.01) -> Any:
    """The pendulum linearisation about upright at rest, ZOH-discretised (u in volts)."""
    import control

    from plants import CartPendulum

    rig = CartPendulum()
    lin = rig.linearize(np.zeros(rig.n_states), np.zeros(rig.n_inputs))
    return rig, control.c2d(lin, dt)


def _reference(k: int) -> float:
    return 0.1 if (k // 500) % 2 == 0 else -0.1


def _closed_loop_states(sysd: Any, mpc: Any, steps: int, seed: int) -> tuple[np.ndarray, list]:
    A, B = np.asarray(sysd.A), np.asarray(sysd.B)[:, :1]
    rng = np.random.default_rng(seed)
    x = np.zeros(A.shape[0])
    x[0] = 0.02
    states, refs = [], []
    for k in range(steps):
        r = np.array([_reference(k)])
        states.append(x.copy())
        refs.append(r)
        u = mpc.step(x, r)
        x = A @ x + B @ u + rng.normal(0.0, 1e-5, A.shape[0])
    return np.asarray(states), refs


def _naive_cvxpy_us(spec: Any, states: np.ndarray, refs: list, target_of: Any) -> np.ndarray:
    import cvxpy as cp

    times = []
    for x0, r in zip(states, refs, strict=True):
        t0 = time.perf_counter()
        target = target_of(r)
        N = spec.horizon
        x = cp.Variable((N + 1, spec.n_x))
        u = cp.Variable((N, spec.n_u))
        cost = 0
        cons = [x[0] == x0]
        for k in range(N):
            cost += cp.quad_form(x[k] - target.x_s, spec.Q) + cp.quad_form(
                u[k] - target.u_s, spec.R
            )
            cons += [x[k + 1] == spec.A @ x[k] + spec.B @ u[k]]
            cons += [u[k] <= spec.u_max, u[k] >= spec.u_min]
        cost += cp.quad_form(x[N] - target.x_s, cp.psd_wrap(spec.P_N))
        cp.Problem(cp.Minimize(cost), cons).solve(solver=cp.OSQP)
        times.append(time.perf_counter() - t0)
    return np.asarray(times) * 1e6


def _daqp_us(spec: Any, states: np.ndarray, refs: list) -> np.ndarray:
    import daqp

    from mpc import condense

    cqp = condense(spec)
    H = np.ascontiguousarray(cqp.H)
    G = np.ascontiguousarray(cqp.G)
    lower = np.full(G.shape[0], -1e30)
    times = []
    for x0, r in zip(states, refs, strict=True):
        t0 = time.perf_counter()
        theta = cqp.theta(x0, None, r)
        daqp.solve(H, cqp.F @ theta, G, cqp.w + cqp.S @ theta, lower)
        times.append(time.perf_counter() - t0)
    return np.asarray(times) * 1e6


def run(*, horizon: int = 50, steps: int = 2000, naive_steps: int = 50, seed: int = 0) -> dict:
    """Run the benchmark and return the JSON-ready result."""
    from mpc import OnlineMPC, TargetCalculator

    rig, sysd = pendulum_model()
    Q = np.diag([10.0, 0.1, 20.0, 0.1])
    R = np.array([[0.05]])
    common = dict(u_min=-10.0, u_max=10.0, tracked_outputs=[1], control_inputs=[0])
    mpc = OnlineMPC(sysd, horizon, Q, R, **common)
    states, refs = _closed_loop_states(sysd, mpc, steps, seed)
    stats = mpc.statistics()
    soft = OnlineMPC(
        sysd,
        horizon,
        Q,
        R,
        x_min=[-np.radians(15.0), -np.inf, -0.45, -np.inf],
        x_max=[np.radians(15.0), np.inf, 0.45, np.inf],
        **common,
    )
    _closed_loop_states(sysd, soft, steps, seed)
    soft_stats = soft.statistics()
    condensed = OnlineMPC(sysd, horizon, Q, R, formulation="condensed", **common)
    _closed_loop_states(sysd, condensed, steps, seed)
    cond_stats = condensed.statistics()
    targets = TargetCalculator(mpc.spec)
    pick = np.linspace(0, steps - 1, naive_steps).astype(int)
    naive = _naive_cvxpy_us(
        mpc.spec, states[pick], [refs[i] for i in pick], lambda r: targets.compute(r)
    )
    daqp_us = _daqp_us(mpc.spec, states, refs)
    median_us = stats.step_median_s * 1e6
    naive_median = float(np.median(naive))
    return {
        "benchmark": "mpc",
        "rig": rig.name,
        "horizon": horizon,
        "steps": steps,
        "qp_variables": mpc.layout.n_variables,
        "qp_constraints": mpc.layout.n_constraints,
        "median_us": median_us,
        "p99_us": stats.step_p99_s * 1e6,
        "max_us": stats.step_max_s * 1e6,
        "iterations_median": stats.iterations_median,
        "solver_median_us": stats.solver_median_s * 1e6,
        "statuses": stats.status_counts,
        "fallbacks": stats.n_fallbacks,
        "condensed_median_us": cond_stats.step_median_s * 1e6,
        "condensed_p99_us": cond_stats.step_p99_s * 1e6,
        "condensed_max_us": cond_stats.step_max_s * 1e6,
        "condensed_iterations_median": cond_stats.iterations_median,
        "condensed_speedup_vs_naive": naive_median / (cond_stats.step_median_s * 1e6),
        "soft_state_median_us": soft_stats.step_median_s * 1e6,
        "soft_state_p99_us": soft_stats.step_p99_s * 1e6,
        "soft_state_iterations_median": soft_stats.iterations_median,
        "naive_cvxpy_steps": int(naive_steps),
        "naive_cvxpy_median_us": naive_median,
        "speedup_vs_naive": naive_median / median_us,
        "daqp_median_us": float(np.median(daqp_us)),
        "daqp_p99_us": float(np.percentile(daqp_us, 99)),
        "ratio_vs_daqp": float(np.median(daqp_us)) / median_us,
        "goal": "median ≤ 50 µs, p99 ≤ 200 µs, ≥ 100× naive",
    }


def _table(res: dict) -> str:
    rows = [
        (
            "OnlineMPC (OSQP, input bounds)",
            res["median_us"],
            res["p99_us"],
            res["max_us"],
            res["steps"],
        ),
        (
            "OnlineMPC condensed (OSQP)",
            res["condensed_median_us"],
            res["condensed_p99_us"],
            res["condensed_max_us"],
            res["steps"],
        ),
        (
            "OnlineMPC + soft state bounds",
            res["soft_state_median_us"],
            res["soft_state_p99_us"],
            float("nan"),
            res["steps"],
        ),
        (
            "DAQP, condensed (peer)",
            res["daqp_median_us"],
            res["daqp_p99_us"],
            float("nan"),
            res["steps"],
        ),
        (
            "naive cvxpy rebuild (peer)",
            res["naive_cvxpy_median_us"],
            float("nan"),
            float("nan"),
            res["naive_cvxpy_steps"],
        ),
    ]
    lines = [
        f"MPC step time, pendulum, N = {res['horizon']} "
        f"({res['qp_variables']} variables, {res['qp_constraints']} constraints)",
        f"{'method':34s} {'median µs':>10s} {'p99 µs':>10s} {'max µs':>10s} {'steps':>6s}",
    ]
    for name, med, p99, mx, n in rows:
        lines.append(f"{name:34s} {med:10.1f} {p99:10.1f} {mx:10.1f} {n:6d}")
    lines.append(
        f"iterations (median): {res['iterations_median']:.0f}; speed-up vs naive: "
        f"{res['speedup_vs_naive']:.0f}× (condensed {res['condensed_speedup_vs_naive']:.0f}×); "
        f"DAQP/OSQP median ratio: {res['ratio_vs_daqp']:.2f}"
    )
    lines.append(f"goal: {res['goal']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``frictionlab bench mpc [--json] [--steps N] ...``."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench mpc", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--horizon", type=int, default=50)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--naive-steps", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    res = run(horizon=args.horizon, steps=args.steps, naive_steps=args.naive_steps, seed=args.seed)
    if args.json:
        from frictionlab.output import print_json

        print_json(res)
    else:
        print(_table(res))
    return 0
