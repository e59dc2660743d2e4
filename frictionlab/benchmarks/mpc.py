"""Benchmark: online MPC step time on the pendulum, N = 50, against three peers in the same run.

The loop: the cart–pendulum linearisation (``plants.CartPendulum``, voltage input) discretised
at 100 Hz, ``OnlineMPC`` with N = 50, |u| ≤ 10 V, tracking a cart square wave (±0.1 m, 5 s
period) with small process noise, ≥ 2000 closed-loop steps on the linear model. Timed: the
whole ``step()`` call in the Python loop (wall clock), as a real-time loop sees it. The
headline rows use ``OnlineMPC``'s default ``formulation="auto"``, which picks the condensed
QP for this problem (no soft state bounds), with its OSQP preset.

Peers, solving the *same* QP (input bounds only, so that all of them solve the identical
problem), on the same states:

* naive cvxpy: rebuild the cvxpy problem every step and solve it with OSQP through cvxpy, as
  people write it first; measured on fewer steps (``--naive-steps``, default 50) because it is
  slow;
* parametrised cvxpy (the fair cvxpy use): one ``cvxpy.Problem`` built once with
  ``Parameter`` objects for the state, the reference (the target is a fixed linear map of it)
  and the previous input (when rate bounds exist), re-solved every step with OSQP through
  cvxpy, warm-started, at our tolerances (eps 1e-4, no polishing, otherwise OSQP's defaults);
  ``--param-steps`` steps (default 300); its commands are checked against ours
  (``cvxpy_param_max_abs_diff_u``). Measured: a median of 25 OSQP iterations per solve on
  cvxpy's canonical form, up to 950 on the transients (with OSQP's duality-gap test off, as
  in our preset, it stops sooner but with command errors of 0.3 V, so the peer keeps OSQP's
  default), plus ~7 ms of cvxpy per solve (parameter mapping, unpacking the objective);
* DAQP: the condensed dense QP (:func:`mpc.condense`) solved by ``daqp.solve`` each step
  (dual active set; it sets up its factorisation on each call).

Further OSQP rows: the same problem in the sparse formulation (``formulation="sparse"``,
states and inputs as variables), and the sparse one with soft state bounds (|α| ≤ 15°,
|x| ≤ 0.45 m) added. Reported: medians, p99 and max in µs, iteration medians, and ratios.
The key ``soft_pendulum_mpc`` (``--soft-steps``) holds the soft-constraint problem of the rig
runner's ``pendulum-mpc`` (:mod:`frictionlab.benchmarks.mpc_soft`): auto (condensed, polished)
vs sparse vs the cvxpy peers, with the command errors against a tight solve.
The machine may be shared: only ratios against a peer measured in the same run are meaningful.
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


def _closed_loop_states(
    sysd: Any, mpc: Any, steps: int, seed: int
) -> tuple[np.ndarray, list, np.ndarray]:
    """States, references and commands of the closed loop (commands shape (steps, 1))."""
    A, B = np.asarray(sysd.A), np.asarray(sysd.B)[:, :1]
    rng = np.random.default_rng(seed)
    x = np.zeros(A.shape[0])
    x[0] = 0.02
    states, refs, commands = [], [], []
    for k in range(steps):
        r = np.array([_reference(k)])
        states.append(x.copy())
        refs.append(r)
        u = mpc.step(x, r)
        commands.append(u)
        x = A @ x + B @ u + rng.normal(0.0, 1e-5, A.shape[0])
    return np.asarray(states), refs, np.asarray(commands)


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


def _weight_root(M: np.ndarray) -> np.ndarray:
    """``L`` with ``Lᵀ L = M`` for a symmetric PSD weight (so ``‖L v‖² = vᵀ M v``)."""
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    return np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T


def _cvxpy_param_us(
    spec: Any, states: np.ndarray, refs: list, u_prevs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times [µs], first inputs (steps, n_u) and OSQP iterations of one parametrised cvxpy
    problem re-solved at every state."""
    import cvxpy as cp

    from mpc import TargetCalculator

    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    # The target is the fixed linear map [x_s; u_s] = T⁺ [0; r] (mpc.target), here as data.
    T_r = TargetCalculator(spec).T_pinv[:, n_x:]
    x0 = cp.Parameter(n_x, name="x0")
    r = cp.Parameter(spec.n_r, name="reference")
    x_s, u_s = T_r[:n_x] @ r, T_r[n_x:] @ r
    x = cp.Variable((N + 1, n_x))
    u = cp.Variable((N, n_u))
    Lq, Lr, Lp = _weight_root(spec.Q), _weight_root(spec.R), _weight_root(spec.P_N)
    # Vectorised over the horizon (rows are time steps): a small expression tree keeps
    # cvxpy's per-solve work (parameter mapping, unpacking the objective) small.
    cost = (
        cp.sum_squares((x[:N] - x_s) @ Lq.T)
        + cp.sum_squares((u - u_s) @ Lr.T)
        + cp.sum_squares(Lp @ (x[N] - x_s))
    )
    cons = [x[0] == x0, x[1:] == x[:N] @ spec.A.T + u @ spec.B.T]
    finite_lo, finite_hi = np.isfinite(spec.u_min), np.isfinite(spec.u_max)
    if finite_lo.any():
        cons.append(u[:, finite_lo] >= np.tile(spec.u_min[finite_lo], (N, 1)))
    if finite_hi.any():
        cons.append(u[:, finite_hi] <= np.tile(spec.u_max[finite_hi], (N, 1)))
    u_prev = None
    if spec.has_rate_bounds:
        u_prev = cp.Parameter(n_u, name="u_prev")
        du = cp.vstack([u[0] - u_prev] + [u[k] - u[k - 1] for k in range(1, N)])
        cons += [du >= np.tile(spec.du_min, (N, 1)), du <= np.tile(spec.du_max, (N, 1))]
    problem = cp.Problem(cp.Minimize(cost), cons)
    assert problem.is_dpp(), "the parametrised peer must be DPP (compiled once)"
    options = dict(
        solver=cp.OSQP,
        warm_start=True,
        eps_abs=1e-4,
        eps_rel=1e-4,
        polishing=False,
        canon_backend=cp.SCIPY_CANON_BACKEND,  # the broadcasting above needs it
    )
    x0.value, r.value = states[0], refs[0]
    if u_prev is not None:
        u_prev.value = u_prevs[0]
    problem.solve(**options)  # compile (canonicalise) outside the timings
    times, inputs, iterations = [], [], []
    for xk, rk, upk in zip(states, refs, u_prevs, strict=True):
        t0 = time.perf_counter()
        x0.value = xk
        r.value = rk
        if u_prev is not None:
            u_prev.value = upk
        problem.solve(**options)
        times.append(time.perf_counter() - t0)
        iterations.append(problem.solver_stats.num_iters)
        inputs.append(np.asarray(u.value[0], dtype=float))
    return np.asarray(times) * 1e6, np.asarray(inputs), np.asarray(iterations)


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


def _p99(values: np.ndarray) -> float:
    return float(np.percentile(values, 99))


def run(
    *,
    horizon: int = 50,
    steps: int = 2000,
    naive_steps: int = 50,
    param_steps: int = 300,
    soft_steps: int = 2000,
    cold_states: int = 50,
    seed: int = 0,
) -> dict:
    """Run the benchmark and return the JSON-ready result.

    ``soft_steps`` > 0 adds the key ``soft_pendulum_mpc``: the soft-constraint problem of the
    rig runner's ``pendulum-mpc`` (:mod:`frictionlab.benchmarks.mpc_soft`), auto (condensed)
    vs the sparse form vs the cvxpy peers on the same states, with the command errors against
    a tight solve. ``cold_states`` > 0 adds the key ``cold_soft_states``: cold solves of the
    review double integrator (:func:`frictionlab.benchmarks.mpc_soft.run_cold`), auto vs
    sparse against cvxpy + Clarabel.
    """
    from mpc import OnlineMPC, TargetCalculator

    rig, sysd = pendulum_model()
    Q = np.diag([10.0, 0.1, 20.0, 0.1])
    R = np.array([[0.05]])
    common = dict(u_min=-10.0, u_max=10.0, tracked_outputs=[1], control_inputs=[0])
    mpc = OnlineMPC(sysd, horizon, Q, R, **common)
    states, refs, commands = _closed_loop_states(sysd, mpc, steps, seed)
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
    sparse = OnlineMPC(sysd, horizon, Q, R, formulation="sparse", **common)
    _closed_loop_states(sysd, sparse, steps, seed)
    sparse_stats = sparse.statistics()
    targets = TargetCalculator(mpc.spec)
    pick = np.linspace(0, steps - 1, naive_steps).astype(int)
    naive = _naive_cvxpy_us(
        mpc.spec, states[pick], [refs[i] for i in pick], lambda r: targets.compute(r)
    )
    n_param = min(param_steps, steps)
    u_prevs = np.vstack([np.zeros((1, 1)), commands[:-1]])
    param_us, param_u, param_iters = _cvxpy_param_us(
        mpc.spec, states[:n_param], refs[:n_param], u_prevs[:n_param]
    )
    daqp_us = _daqp_us(mpc.spec, states, refs)
    median_us = stats.step_median_s * 1e6
    naive_median = float(np.median(naive))
    param_median = float(np.median(param_us))
    daqp_median = float(np.median(daqp_us))
    soft_rows: dict = {}
    if soft_steps > 0:
        from frictionlab.benchmarks.mpc_soft import run_soft

        soft_rows = run_soft(
            steps=soft_steps,
            naive_steps=min(naive_steps, 20),
            param_steps=min(param_steps, 150),
            seed=seed,
        )
    cold_rows: dict = {}
    if cold_states > 0:
        from frictionlab.benchmarks.mpc_soft import run_cold

        cold_rows = run_cold(states=cold_states, seed=seed)
    return {
        "benchmark": "mpc",
        "rig": rig.name,
        "horizon": horizon,
        "steps": steps,
        "formulation": mpc.formulation,
        "osqp_settings": {
            k: getattr(mpc.settings, k)
            for k in ("alpha", "check_termination", "eps_abs", "eps_rel", "rho")
        },
        "qp_variables": mpc.layout.n_variables,
        "qp_constraints": mpc.layout.n_constraints,
        "median_us": median_us,
        "p99_us": stats.step_p99_s * 1e6,
        "max_us": stats.step_max_s * 1e6,
        "iterations_median": stats.iterations_median,
        "iterations_max": stats.iterations_max,
        "solver_median_us": stats.solver_median_s * 1e6,
        "solver_p99_us": stats.solver_p99_s * 1e6,
        "python_overhead_median_us": median_us - stats.solver_median_s * 1e6,
        "statuses": stats.status_counts,
        "fallbacks": stats.n_fallbacks,
        "sparse_median_us": sparse_stats.step_median_s * 1e6,
        "sparse_p99_us": sparse_stats.step_p99_s * 1e6,
        "sparse_max_us": sparse_stats.step_max_s * 1e6,
        "sparse_iterations_median": sparse_stats.iterations_median,
        "sparse_qp_variables": sparse.layout.n_variables,
        "soft_state_median_us": soft_stats.step_median_s * 1e6,
        "soft_state_p99_us": soft_stats.step_p99_s * 1e6,
        "soft_state_iterations_median": soft_stats.iterations_median,
        "naive_cvxpy_steps": int(naive_steps),
        "naive_cvxpy_median_us": naive_median,
        "naive_cvxpy_p99_us": _p99(naive),
        "speedup_vs_naive": naive_median / median_us,
        "cvxpy_param_steps": int(n_param),
        "cvxpy_param_median_us": param_median,
        "cvxpy_param_p99_us": _p99(param_us),
        "cvxpy_param_max_abs_diff_u": float(np.max(np.abs(param_u - commands[:n_param]))),
        "cvxpy_param_iterations_median": float(np.median(param_iters)),
        "speedup_vs_cvxpy_param": param_median / median_us,
        "daqp_median_us": daqp_median,
        "daqp_p99_us": _p99(daqp_us),
        "ratio_vs_daqp": daqp_median / median_us,
        "goal": "median ≤ 50 µs, p99 ≤ 200 µs, ≥ 100× naive",
        **({"soft_pendulum_mpc": soft_rows} if soft_rows else {}),
        **({"cold_soft_states": cold_rows} if cold_rows else {}),
    }


def _table(res: dict) -> str:
    nan = float("nan")
    rows = [
        (
            f"OnlineMPC ({res['formulation']}, OSQP)",
            res["median_us"],
            res["p99_us"],
            res["max_us"],
            res["steps"],
        ),
        (
            "OnlineMPC sparse (OSQP)",
            res["sparse_median_us"],
            res["sparse_p99_us"],
            res["sparse_max_us"],
            res["steps"],
        ),
        (
            "OnlineMPC + soft state bounds",
            res["soft_state_median_us"],
            res["soft_state_p99_us"],
            nan,
            res["steps"],
        ),
        ("DAQP, condensed (peer)", res["daqp_median_us"], res["daqp_p99_us"], nan, res["steps"]),
        (
            "cvxpy Parameters + OSQP (peer)",
            res["cvxpy_param_median_us"],
            res["cvxpy_param_p99_us"],
            nan,
            res["cvxpy_param_steps"],
        ),
        (
            "naive cvxpy rebuild (peer)",
            res["naive_cvxpy_median_us"],
            res["naive_cvxpy_p99_us"],
            nan,
            res["naive_cvxpy_steps"],
        ),
    ]
    lines = [
        f"MPC step time, pendulum, N = {res['horizon']} "
        f"({res['qp_variables']} variables, {res['qp_constraints']} constraints; sparse form "
        f"{res['sparse_qp_variables']} variables)",
        f"{'method':34s} {'median µs':>10s} {'p99 µs':>10s} {'max µs':>10s} {'steps':>6s}",
    ]
    for name, med, p99, mx, n in rows:
        lines.append(f"{name:34s} {med:10.1f} {p99:10.1f} {mx:10.1f} {n:6d}")
    lines.append(
        f"iterations (median): {res['iterations_median']:.0f} (sparse "
        f"{res['sparse_iterations_median']:.0f}); speed-up vs naive: "
        f"{res['speedup_vs_naive']:.0f}×, vs cvxpy Parameters: "
        f"{res['speedup_vs_cvxpy_param']:.1f}×; DAQP/OSQP median ratio: "
        f"{res['ratio_vs_daqp']:.2f}"
    )
    lines.append(
        f"cvxpy Parameters vs ours: max |Δu| = {res['cvxpy_param_max_abs_diff_u']:.1e} V; "
        f"solver {res['solver_median_us']:.1f} µs, Python "
        f"{res['python_overhead_median_us']:.1f} µs of the median step"
    )
    lines.append(f"goal: {res['goal']}")
    soft = res.get("soft_pendulum_mpc")
    if soft:
        lines.append("")
        lines.append(
            f"soft state bounds: {soft['problem']}, N = {soft['horizon']}, "
            f"dt = {soft['sample_time_s'] * 1e3:g} ms, ρ = {soft['soft_penalty']:g}; "
            f"|Δu| against a tight solve [V]"
        )
        if "setup_median_ms" in soft:
            lines.append(
                f"setup {soft['setup_median_ms']:.1f} ms (median of 3) + sparse peer built by "
                f"warm_up() or on first need {soft['sparse_peer_build_median_ms']:.1f} ms"
            )
        lines.append(
            f"{'segment / method':40s} {'median µs':>10s} {'p99 µs':>10s} {'it med':>7s} "
            f"{'|Δu| med':>9s} {'|Δu| max':>9s}"
        )
        nan = float("nan")
        for segment in ("calm", "active_slacks"):
            seg = soft[segment]
            lines.append(
                f"{segment} ({seg['active_steps']} of {seg['steps']} steps with active slacks)"
            )
            for name, key in (
                (f"  OnlineMPC auto ({soft['formulation']})", ""),
                ("  OnlineMPC sparse", "sparse_"),
            ):
                lines.append(
                    f"{name:40s} {seg[key + 'median_us']:10.1f} {seg[key + 'p99_us']:10.1f} "
                    f"{seg[key + 'iterations_median']:7.0f} "
                    f"{seg[key + 'abs_diff_u_median']:9.1e} {seg[key + 'abs_diff_u_max']:9.1e}"
                )
            for name, key in (
                ("  cvxpy Parameters + OSQP (peer)", "cvxpy_param_"),
                ("  naive cvxpy rebuild (peer)", "naive_cvxpy_"),
            ):
                lines.append(
                    f"{name:40s} {seg[key + 'median_us']:10.1f} {seg[key + 'p99_us']:10.1f} "
                    f"{nan:7.0f} {nan:9.1e} {nan:9.1e}"
                )
            lines.append(
                f"  sparse/auto median {seg['ratio_sparse_vs_auto']:.2f}; speed-up vs naive "
                f"{seg['speedup_vs_naive']:.0f}×, vs cvxpy Parameters "
                f"{seg['speedup_vs_cvxpy_param']:.1f}×; hard shortcut certified "
                f"{seg['hard_shortcut_certified']} steps ({seg['active_set_finished']} by the "
                f"active-set finish); auto: {seg['inaccurate_steps']} inaccurate, "
                f"{seg['fallbacks']} fallbacks, iterations p99 {seg['iterations_p99']:.0f}, "
                f"|Δu| p99 {seg['abs_diff_u_p99']:.1e}; exact references "
                f"{seg['reference_exact_steps']}"
            )
    cold = res.get("cold_soft_states")
    if cold:
        lines.append("")
        lines.append(
            f"cold soft solves: {cold['problem']}, {cold['states']} random states, default "
            f"settings (400 iterations); |Δu| against cvxpy + Clarabel"
        )
        lines.append(
            f"{'method':40s} {'median µs':>10s} {'p99 µs':>10s} {'fallbk':>7s} {'inacc':>6s} "
            f"{'|Δu| med':>9s} {'|Δu| max':>9s}"
        )
        for name in ("auto", "sparse"):
            row = cold[name]
            lines.append(
                f"{'  OnlineMPC ' + name + ' (' + row['formulation'] + ')':40s} "
                f"{row['median_us']:10.1f} {row['p99_us']:10.1f} {row['fallbacks']:7d} "
                f"{row['inaccurate_steps']:6d} {row['abs_diff_u_median']:9.1e} "
                f"{row['abs_diff_u_max']:9.1e}"
            )
        auto = cold["auto"]
        lines.append(
            f"  sparse/auto median {cold['ratio_sparse_vs_auto']:.2f}; auto: dense finishes "
            f"{auto['dense_finishes']} ({auto['cold_finishes']} on cold steps), sparse peer "
            f"solves {auto['sparse_peer_solves']}"
        )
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
    parser.add_argument("--param-steps", type=int, default=300)
    parser.add_argument(
        "--soft-steps",
        type=int,
        default=2000,
        help="steps of the soft-constraint pendulum-mpc rows (0: skip them)",
    )
    parser.add_argument(
        "--cold-states",
        type=int,
        default=50,
        help="cold random states of the soft double-integrator rows (0: skip them)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    res = run(
        horizon=args.horizon,
        steps=args.steps,
        naive_steps=args.naive_steps,
        param_steps=args.param_steps,
        soft_steps=args.soft_steps,
        cold_states=args.cold_states,
        seed=args.seed,
    )
    if args.json:
        from frictionlab.output import print_json

        print_json(res)
    else:
        print(_table(res))
    return 0
