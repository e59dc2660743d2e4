"""The soft-constraint row of ``frictionlab bench mpc``: the rig runner's ``pendulum-mpc``.

The problem of ``frictionlab.controller_registry``'s ``pendulum-mpc`` (the pendulum
linearisation, force-free volt input, N = 20, Q = diag(100, 1, 50, 1), R = 0.1, |u| ≤ 10 V,
soft |α| ≤ 15° and |x| ≤ 0.5 m with the ℓ1 penalty ρ = 1e3) at the runner's 500 Hz. The
closed loop starts outside the bounds, steps the cart setpoint and is kicked every 500 steps,
so that the slacks are active on part of the run; every controller sees the same states (the
loop is driven by a tight solve, which is also the accuracy reference). Where the tight solve
does not finish (OSQP at eps 1e-10 stops at its 2·10⁵-iteration budget on a few kicked steps,
up to 0.46 V off), the reference is the exact soft problem solved by cvxpy + Clarabel instead
(``reference_exact_steps``).

Timed on the same states: ``OnlineMPC`` with ``formulation="auto"`` (the condensed, polished
form), the sparse form with its real-time preset, the naive cvxpy rebuild and the parametrised
cvxpy problem (both with the slacks, OSQP through cvxpy), as in :mod:`frictionlab.benchmarks.mpc`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def pendulum_mpc_law(sample_time_s: float, **kw: Any) -> Any:
    """The ``OnlineMPC`` of the registry's ``pendulum-mpc`` (its default parameters)."""
    from frictionlab.controller_registry import pendulum_mpc_law as registry_law

    return registry_law(sample_time_s, **kw)


def _soft_problem(spec: Any, x0: Any, x_s: Any, u_s: Any) -> tuple[Any, Any]:
    """The soft MPC QP in cvxpy; ``x0, x_s, u_s`` are arrays or Parameters (affine in them)."""
    import cvxpy as cp

    from frictionlab.benchmarks.mpc import _weight_root

    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    J = spec.bounded_states
    x = cp.Variable((N + 1, n_x))
    u = cp.Variable((N, n_u))
    s = cp.Variable((N, J.size), nonneg=True)
    Lq, Lr, Lp = _weight_root(spec.Q), _weight_root(spec.R), _weight_root(spec.P_N)
    ones = np.ones((N, 1))
    cost = (
        cp.sum_squares((x[:N] - ones @ cp.reshape(x_s, (1, n_x), order="C")) @ Lq.T)
        + cp.sum_squares((u - ones @ cp.reshape(u_s, (1, n_u), order="C")) @ Lr.T)
        + cp.sum_squares(Lp @ (x[N] - x_s))
        + cp.sum(s @ spec.soft_penalty[J])
    )
    if spec.soft_quadratic:
        cost += spec.soft_quadratic * cp.sum_squares(s)
    cons = [x[0] == x0, x[1:] == x[:N] @ spec.A.T + u @ spec.B.T]
    cons += [u >= np.tile(spec.u_min, (N, 1)), u <= np.tile(spec.u_max, (N, 1))]
    hi, lo = np.tile(spec.x_max[J], (N, 1)), np.tile(spec.x_min[J], (N, 1))
    cons += [x[1:, J] <= hi + s, x[1:, J] >= lo - s]
    return cp.Problem(cp.Minimize(cost), cons), u


def _exact_soft(spec: Any, x0: Any, x_s: Any, u_s: Any) -> tuple[np.ndarray, float]:
    """First input and largest slack of the soft problem solved by cvxpy + Clarabel at 1e-12."""
    import cvxpy as cp

    problem, u = _soft_problem(spec, x0, x_s, u_s)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    s = next(v for v in problem.variables() if v.attributes["nonneg"])
    return np.asarray(u.value[0]), float(np.max(s.value))


def _naive_us(spec: Any, states: np.ndarray, targets: list) -> np.ndarray:
    import cvxpy as cp

    times = []
    for x0, (x_s, u_s) in zip(states, targets, strict=True):
        t0 = time.perf_counter()
        problem, _ = _soft_problem(spec, x0, x_s, u_s)
        problem.solve(solver=cp.OSQP)
        times.append(time.perf_counter() - t0)
    return np.asarray(times) * 1e6


def _param_us(spec: Any, states: np.ndarray, targets: list) -> tuple[np.ndarray, np.ndarray]:
    """Times [µs] and first inputs of one parametrised soft problem re-solved per state."""
    import cvxpy as cp

    x0 = cp.Parameter(spec.n_x)
    x_s = cp.Parameter(spec.n_x)
    u_s = cp.Parameter(spec.n_u)
    problem, u = _soft_problem(spec, x0, x_s, u_s)
    options = dict(
        solver=cp.OSQP,
        warm_start=True,
        eps_abs=1e-4,
        eps_rel=1e-4,
        polishing=False,
        canon_backend=cp.SCIPY_CANON_BACKEND,
    )
    x0.value, (x_s.value, u_s.value) = states[0], targets[0]
    problem.solve(**options)  # compile outside the timings
    times, inputs = [], []
    for xk, (xs_k, us_k) in zip(states, targets, strict=True):
        t0 = time.perf_counter()
        x0.value, x_s.value, u_s.value = xk, xs_k, us_k
        problem.solve(**options)
        times.append(time.perf_counter() - t0)
        inputs.append(float(u.value[0, 0]) if u.value is not None else np.nan)
    return np.asarray(times) * 1e6, np.asarray(inputs)


def _segment(
    sample_time_s: float,
    *,
    calm: bool,
    steps: int,
    naive_steps: int,
    param_steps: int,
    seed: int,
) -> dict:
    """One closed loop, timed for auto vs sparse vs the cvxpy peers on the same states.

    ``calm``: small noise around cart setpoints ±0.1 m, the slacks never active (a rig in
    normal operation). Otherwise: from outside the bounds (α = 0.3 rad > 15°), setpoint steps
    to 0.4 m and a kick every 500 steps, the slacks active on most steps.
    """
    from mpc import OSQPSettings, SolveStatus

    tight = pendulum_mpc_law(sample_time_s, formulation="sparse", settings=OSQPSettings.tight())
    fast = pendulum_mpc_law(sample_time_s)
    sparse = pendulum_mpc_law(sample_time_s, formulation="sparse")
    A, B = tight.spec.A, tight.spec.B
    rng = np.random.default_rng(seed)
    x = np.array([0.02, 0.0, 0.0, 0.0]) if calm else np.array([0.3, 0.0, 0.4, 0.0])
    states, refs, targets, u_ref, active = [], [], [], [], []
    n_exact = 0
    for k in range(steps):
        if calm:
            r = [0.1 if (k // 500) % 2 else -0.1]
        else:
            r = [0.0 if (k // 500) % 2 == 0 else 0.4]
        ref = tight.solve(x, r)
        u_k, slack_max = ref.u, float(ref.slack.max())
        if ref.status is not SolveStatus.OPTIMAL:
            u_k, slack_max = _exact_soft(tight.spec, x, ref.target.x_s, ref.target.u_s)
            n_exact += 1
        states.append(x.copy())
        refs.append(r)
        targets.append((ref.target.x_s.copy(), ref.target.u_s.copy()))
        u_ref.append(float(u_k[0]))
        active.append(slack_max > 1e-6)
        x = A @ x + B @ u_k + rng.normal(0.0, [1e-4, 1e-2, 1e-5, 1e-3])
        if not calm and k % 500 == 250:
            x = x + np.array([0.08, 0.5, 0.0, 0.3])
    # Each controller alone over the recorded states (as in a control loop: no other solver
    # between its steps), its commands compared with the tight ones afterwards.
    errors = {}
    for name, law in (("fast", fast), ("sparse", sparse)):
        commands = [float(law.step(xk, rk)[0]) for xk, rk in zip(states, refs, strict=True)]
        errors[name] = np.abs(np.asarray(commands) - np.asarray(u_ref))
    err_fast, err_sparse = errors["fast"], errors["sparse"]
    st, sp_st = fast.statistics(), sparse.statistics()
    act = np.asarray(active)
    X = np.asarray(states)
    pick = np.linspace(0, steps - 1, min(naive_steps, steps)).astype(int)
    naive = _naive_us(fast.spec, X[pick], [targets[i] for i in pick])
    n_param = min(param_steps, steps)
    param, param_u = _param_us(fast.spec, X[:n_param], targets[:n_param])
    median_us = st.step_median_s * 1e6

    def errs(e: np.ndarray, prefix: str) -> dict:
        return {
            f"{prefix}abs_diff_u_median": float(np.median(e)),
            f"{prefix}abs_diff_u_p99": float(np.percentile(e, 99)),
            f"{prefix}abs_diff_u_max": float(np.max(e)),
            f"{prefix}abs_diff_u_active_median": float(np.median(e[act])) if act.any() else 0.0,
            f"{prefix}abs_diff_u_active_max": float(np.max(e[act])) if act.any() else 0.0,
        }

    return {
        "steps": steps,
        "active_steps": int(act.sum()),
        "median_us": median_us,
        "p99_us": st.step_p99_s * 1e6,
        "max_us": st.step_max_s * 1e6,
        "solver_median_us": st.solver_median_s * 1e6,
        "iterations_median": st.iterations_median,
        "iterations_max": st.iterations_max,
        "statuses": st.status_counts,
        "fallbacks": st.n_fallbacks,
        "hard_shortcut_certified": fast.hard_shortcut_counts[1],
        "active_set_finished": shortcut_finished(fast),
        "reference_exact_steps": n_exact,
        "iterations_p99": st.iterations_p99,
        "inaccurate_steps": int(st.status_counts.get("optimal_inaccurate", 0)),
        **errs(np.asarray(err_fast), ""),
        "sparse_median_us": sp_st.step_median_s * 1e6,
        "sparse_p99_us": sp_st.step_p99_s * 1e6,
        "sparse_max_us": sp_st.step_max_s * 1e6,
        "sparse_solver_median_us": sp_st.solver_median_s * 1e6,
        "sparse_iterations_median": sp_st.iterations_median,
        "sparse_statuses": sp_st.status_counts,
        "sparse_fallbacks": sp_st.n_fallbacks,
        **errs(np.asarray(err_sparse), "sparse_"),
        "ratio_sparse_vs_auto": sp_st.step_median_s / st.step_median_s,
        "naive_cvxpy_steps": len(pick),
        "naive_cvxpy_median_us": float(np.median(naive)),
        "naive_cvxpy_p99_us": float(np.percentile(naive, 99)),
        "speedup_vs_naive": float(np.median(naive)) / median_us,
        "cvxpy_param_steps": n_param,
        "cvxpy_param_median_us": float(np.median(param)),
        "cvxpy_param_p99_us": float(np.percentile(param, 99)),
        "cvxpy_param_abs_diff_u_median": float(
            np.median(np.abs(param_u - np.asarray(u_ref[:n_param])))
        ),
        "speedup_vs_cvxpy_param": float(np.median(param)) / median_us,
    }


def shortcut_finished(law: Any) -> int:
    """Plans of ``law`` certified by the active-set finish (:mod:`mpc.active_set`), 0 if none."""
    shortcut = getattr(law, "_shortcut", None)
    return int(getattr(shortcut, "finished", 0))


def run_soft(
    *,
    sample_time_s: float = 0.002,
    steps: int = 2000,
    naive_steps: int = 20,
    param_steps: int = 150,
    seed: int = 0,
) -> dict:
    """The soft-constraint pendulum rows (JSON-ready): a calm and an active-slack segment."""
    setup_s, build_s = [], []
    for _ in range(3):  # the law's setup, and the sparse peer's build that warm_up() does
        t0 = time.perf_counter()
        law = pendulum_mpc_law(sample_time_s)
        setup_s.append(time.perf_counter() - t0)
        build_s.append(float(law.warm_up()) if hasattr(law, "warm_up") else 0.0)
    kw = dict(steps=steps, naive_steps=naive_steps, param_steps=param_steps, seed=seed)
    return {
        # Setup of OnlineMPC without the sparse peer (built on first need or by warm_up()),
        # and that build: their sum is the setup when the peer was built eagerly.
        "setup_median_ms": 1e3 * float(np.median(setup_s)),
        "sparse_peer_build_median_ms": 1e3 * float(np.median(build_s)),
        "problem": "pendulum-mpc (controller registry defaults)",
        "sample_time_s": sample_time_s,
        "horizon": law.spec.horizon,
        "soft_penalty": float(np.max(law.spec.soft_penalty[law.spec.bounded_states])),
        "formulation": law.formulation,
        "qp_variables": law.layout.n_variables,
        "qp_constraints": law.layout.n_constraints,
        "calm": _segment(sample_time_s, calm=True, **kw),
        "active_slacks": _segment(sample_time_s, calm=False, **kw),
    }


def review_double_integrator(**kw: Any) -> Any:
    """The reviewer's cold-start problem: a double integrator (dt = 0.1 s, N = 15,
    Q = diag(10, 1), R = 0.1, |u| ≤ 1, |Δu| ≤ 0.3, soft |v| ≤ 0.5 with ρ = 50) as
    ``OnlineMPC(**kw)``."""
    import control

    from mpc import OnlineMPC

    dt = 0.1
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[0.5 * dt**2], [dt]])
    sys_d = control.ss(A, B, np.eye(2), np.zeros((2, 1)), dt)
    return OnlineMPC(
        sys_d, 15, np.diag([10.0, 1.0]), [[0.1]], u_min=-1, u_max=1, du_min=-0.3, du_max=0.3,
        x_min=[-np.inf, -0.5], x_max=[np.inf, 0.5], soft_penalty=50.0, **kw,
    )  # fmt: skip


def _cold_reference(spec: Any, x0: np.ndarray, u_prev: float) -> float:
    """First input of the review problem by cvxpy + Clarabel (with the rate rows)."""
    import cvxpy as cp

    N = spec.horizon
    x = cp.Variable((N + 1, 2))
    u = cp.Variable((N, 1))
    s = cp.Variable(N, nonneg=True)
    cons = [x[0] == x0]
    cost = 0
    for k in range(N):
        prev = u[k - 1] if k else np.array([u_prev])
        cons += [x[k + 1] == spec.A @ x[k] + spec.B @ u[k], cp.abs(u[k]) <= 1]
        cons += [cp.abs(u[k] - prev) <= 0.3, cp.abs(x[k + 1, 1]) <= 0.5 + s[k]]
        cost += cp.quad_form(x[k], spec.Q) + cp.quad_form(u[k], spec.R) + 50.0 * s[k]
    cost += cp.quad_form(x[N], spec.P_N)
    problem = cp.Problem(cp.Minimize(cost), cons)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return float(np.asarray(u.value)[0, 0])


def run_cold(*, states: int = 50, seed: int = 0) -> dict:
    """Cold soft solves (JSON-ready): the review double integrator from ``states`` seeded
    random states and previous inputs, one controller per form for all of them (every solve
    starts from an unrelated iterate), at the default settings (400 iterations). For ``auto``
    (condensed with the dense finish and the sparse peer) and ``sparse``: QP fallbacks,
    inaccurate steps, |Δu| against cvxpy + Clarabel, step median / p99 [µs]."""
    rng = np.random.default_rng(seed)
    cases = [(rng.uniform([-3, -0.8], [3, 0.8]), float(rng.uniform(-1, 1))) for _ in range(states)]
    laws = {
        "auto": review_double_integrator(),
        "sparse": review_double_integrator(formulation="sparse"),
    }
    refs = [_cold_reference(laws["sparse"].spec, x0, up) for x0, up in cases]
    out: dict = {"problem": "review double integrator (N = 15, ρ = 50)", "states": states}
    for name, law in laws.items():
        law.solve(cases[0][0], u_prev=[cases[0][1]])  # first call outside the timing
        times, errs, fallbacks, inaccurate = [], [], 0, 0
        for (x0, up), u_ref in zip(cases, refs, strict=True):
            t0 = time.perf_counter()
            sol = law.solve(x0, u_prev=[up])
            times.append(time.perf_counter() - t0)
            errs.append(abs(float(sol.u[0]) - u_ref))
            fallbacks += sol.source.name != "QP"
            inaccurate += sol.status.name == "OPTIMAL_INACCURATE"
        t = np.asarray(times) * 1e6
        e = np.asarray(errs)
        out[name] = {
            "formulation": law.formulation,
            "fallbacks": fallbacks,
            "inaccurate_steps": inaccurate,
            "abs_diff_u_median": float(np.median(e)),
            "abs_diff_u_max": float(e.max()),
            "median_us": float(np.median(t)),
            "p99_us": float(np.percentile(t, 99)),
            "dense_finishes": int(getattr(law, "dense_finishes", 0)),
            "cold_finishes": int(getattr(law, "cold_finishes", 0)),
            "sparse_peer_solves": int(getattr(law, "sparse_peer_solves", 0)),
        }
    out["ratio_sparse_vs_auto"] = out["sparse"]["median_us"] / out["auto"]["median_us"]
    return out
