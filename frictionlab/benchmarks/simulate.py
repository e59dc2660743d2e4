"""Benchmark: simulated seconds per wall-clock second of the pendulum with friction.

Ours: :func:`plants.simulate` (fixed-step RK4 at 1 kHz with exact stick–slip, LQR at 100 Hz) for
one trajectory, and :func:`plants.simulate_batch` for a batch (friction levels and initial
angles varied), each three ways: the compiled closed loop (the LQR's matrices, the sensors, the
saturation and the numba-compiled physics in one kernel, :mod:`plants._compiled_closed_loop`;
the batch in blocks of vectorised lanes, :func:`plants._closed_loop_kernels.closed_loop_lanes`,
spread over numba's threads, and once more on one thread for the cost per core), the compiled
physics with the controller stepped from
Python at every sample (the LQR seen only through the Controller protocol), and the
pure-Python reference (``compiled=False``). A physics-only row (``RigSimulation.advance`` in
10 ms chunks, no controller) shows what the Python controller costs. The batch rows also give
the wall time per physics step per trajectory [ns] (aggregate over the threads). Peer, in the same run on the same model: ``scipy.integrate.solve_ivp`` (RK45,
rtol 1e-6, atol 1e-9) on ``CartPendulum.dynamics`` with ``sign()`` Coulomb friction, restarted at
every controller sample with the command held (the same ZOH closed loop).

Creep: the hanging pendulum's cart is launched at 0.3 m/s against its 3 N Coulomb friction with a
constant 2 N push, below the 4 N break-away: it must stop and then stay exactly at rest. We
report how far each method lets it drift during the stick phase (from the stop until the end),
and the largest cart speed there: ours, solve_ivp RK45 with sign() friction (which stalls at the
stop: the discontinuity drives its step size to nothing; each peer run has a wall-time budget),
and solve_ivp LSODA with the common tanh(v/1e-4 m/s) regularisation (which creeps).

Reported: median (and p99) wall time over ``--repeats`` runs after one warm-up run (the
solve_ivp peer: one run, within its wall-time budget), simulated seconds per wall second (the
real-time factor), ratios to the peer, the wall time per physics step per trajectory [ns] and
that times the threads used (the cost per core), the lane kernel's own share of the batch row
(the rest is Python set-up: the variants' constants, the noise, the event rows), the
goals and whether they are met (the goal line is the B x 1 s row on all threads; two extra,
labelled rows run the same batch 10x longer, which amortises the set-up, with the 1-thread /
all-threads wall ratio of each pair), numba's thread count and the load average before and after
(other work on the machine slows every row; the ratios, measured in the same run, are what
carry over). The JIT cost is kept out of the timings and reported
on its own: the warm-up (import numba, load the kernels from numba's disk cache or compile
them) and, with ``--cold-jit``, a compile from scratch in a subprocess with an empty cache.

The goal row measures what a user gets from the library's defaults on a first call: numba's
workers pinned one to a CPU where the library pins them by default (:mod:`plants._thread_pinning`:
the workqueue layer, 2+ threads, as many allowed CPUs; not with ``FRICTIONLAB_PIN_THREADS=0``),
and for every timed repeat new parameter objects, built outside the timer — a new
:class:`plants.CartPendulumParamsBatch` (the documented Monte-Carlo path; :data:`GOAL_PATH`),
so no kernel constants kept on a batch object and no list cache keyed on the elements'
identity carry over between repeats. Labelled extra rows: the same batch from a new list of
dataclasses each repeat, and (where the library pinned, unless ``--no-unpinned-row``) with
numba's workers released to the OS (as with ``FRICTIONLAB_PIN_THREADS=0``; pinned again
after): the pinning avoids the 2-vCPU development VM's scheduler waking both workers on one
vCPU (2 threads then as slow as 1).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

#: The stick-phase scenario: hanging pendulum, cart launched against friction, a push below
#: break-away.
CREEP_X0 = (np.pi, 0.0, 0.0, 0.3)
CREEP_FORCE_N = 2.0
#: How the goal's batch rows pass their parameter variants: a new
#: :class:`plants.CartPendulumParamsBatch` each repeat (the documented Monte-Carlo path); an
#: extra row passes a new list of dataclasses each repeat.
GOAL_PATH = "params batch"


#: p99 wall time [s] of every timed call, by the median it was reported with (see row()).
_P99: dict[float, float] = {}
#: Median process CPU time [s] (all threads) of the same calls, keyed likewise: on a shared
#: machine wall time over CPU time shows whether the threads got their cores.
_CPU: dict[float, float] = {}


def _median_time(
    fn: Callable[..., Any], repeats: int, fresh: Callable[[], Any] | None = None
) -> tuple[float, Any]:
    """Median wall time of ``repeats`` calls after one untimed warm-up call.

    ``fresh``: called before every call, outside the timer, its result passed to ``fn``
    (fresh inputs for each repeat, so that nothing the library keeps with an input object,
    or keyed on its identity, is reused by the next repeat).

    The p99 of the same calls is kept in :data:`_P99` under the median (with few repeats
    it is close to the slowest call).
    """
    out = fn() if fresh is None else fn(fresh())
    times, cpu = [], []
    for _ in range(repeats):
        args = () if fresh is None else (fresh(),)
        c0 = time.process_time()
        t0 = time.perf_counter()
        out = fn(*args)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    median = float(np.median(times))
    _P99[median] = float(np.percentile(times, 99))
    _CPU[median] = float(np.median(cpu))
    return median, out


class _BudgetExhausted(Exception):
    """The peer integrator ran out of its wall-clock budget (it stalls at a discontinuity)."""


def _budgeted(rhs: Callable[[float, np.ndarray], np.ndarray], budget_s: float) -> Any:
    """Wrap an ODE right-hand side so that it raises once ``budget_s`` of wall time is used."""
    deadline = time.perf_counter() + budget_s
    state = {"evals": 0, "t": 0.0}

    def wrapped(t: float, x: np.ndarray) -> np.ndarray:
        state["evals"] += 1
        state["t"] = max(state["t"], t)
        if state["evals"] % 256 == 0 and time.perf_counter() > deadline:
            raise _BudgetExhausted
        return rhs(t, x)

    wrapped.state = state  # type: ignore[attr-defined]
    return wrapped


def _coulomb_model(rig: Any, smoothing_m_s: float | None) -> Callable[..., np.ndarray]:
    """The rig's dynamics with sign() friction, or tanh(v/eps) friction when smoothing is set."""
    if smoothing_m_s is None:
        return rig.dynamics
    smooth = rig.with_params(coulomb_force_n=0.0, breakaway_force_n=0.0)
    fc = rig.params.coulomb_force_n
    p = rig.params
    J, Mt, mlc = (
        p.rod_inertia_pivot_kgm2,
        p.cart_mass_kg + p.rod_mass_kg,
        p.rod_mass_kg * p.rod_length_m / 2,
    )

    def dynamics(t: float, x: np.ndarray, u: Any, d: Any = None) -> np.ndarray:
        xdot = smooth.dynamics(t, x, u, d)
        f = -fc * np.tanh(x[3] / smoothing_m_s)
        mc = mlc * np.cos(x[0])
        det = J * Mt - mc * mc
        xdot[1] += -mc / det * f
        xdot[3] += J / det * f
        return xdot

    return dynamics


def _held(model: Callable[..., np.ndarray], u: list[float]) -> Callable[..., np.ndarray]:
    """``f(t, x) = model(t, x, u)`` with the input held."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return model(t, x, u)

    return rhs


def _solve_ivp_closed_loop(
    rig: Any, controller: Any, t_final: float, x0: Any, budget_s: float
) -> dict[str, Any]:
    """The ZOH closed loop integrated by solve_ivp between samples (sign() friction)."""
    from scipy.integrate import solve_ivp

    ts = controller.sample_time
    controller.reset()
    x = np.asarray(x0, dtype=float)
    lo, hi = rig.input_limits
    n = round(t_final / ts)
    holder: dict[str, Any] = {"u": np.zeros(1)}
    rhs = _budgeted(lambda t, s: rig.dynamics(t, s, holder["u"]), budget_s)
    t0 = time.perf_counter()
    reached, stalled = 0.0, False
    try:
        for k in range(n):
            holder["u"] = np.clip(controller.step(k * ts, rig.output(x)), lo, hi)
            sol = solve_ivp(rhs, (k * ts, (k + 1) * ts), x, rtol=1e-6, atol=1e-9)
            x = sol.y[:, -1]
            reached = (k + 1) * ts
    except _BudgetExhausted:
        stalled = True
        reached = max(reached, rhs.state["t"])
    wall = time.perf_counter() - t0
    return {
        "sim_s": reached,
        "wall_s": wall,
        "stalled": stalled,
        "x": x,
        "evals": rhs.state["evals"],
    }


def _creep(rig: Any, t_final: float, budget_s: float) -> dict[str, Any]:
    """Drift of the cart in the stick phase: ours against solve_ivp (sign() and tanh friction)."""
    from scipy.integrate import solve_ivp

    import plants
    from plants.events import EventKind

    sim = plants.RigSimulation(rig, x0=CREEP_X0, dt=1e-3)
    sim.advance([CREEP_FORCE_N], t_final)
    sticks = [e for e in sim.events if e.kind is EventKind.STICK]
    if not sticks:
        raise RuntimeError("the creep scenario did not stick; check the rig's friction values")
    t_stop = sticks[0].t
    out: dict[str, Any] = {
        "t_stop_s": t_stop,
        "stick_phase_s": t_final - t_stop,
        "ours": {
            "drift_m": float(abs(sim.x[2] - sticks[0].position)),
            "max_speed_m_s": float(abs(sim.x[3])),
            "stalled": False,
            "reached_s": t_final,
        },
    }
    # sign() with RK45 (the classic explicit choice); tanh(v/1e-4) is stiff, so LSODA.
    variants = (("solve_ivp_sign", None, "RK45"), ("solve_ivp_tanh_1e-4", 1e-4, "LSODA"))
    for label, eps, method in variants:
        model = _coulomb_model(rig, eps)
        rhs = _budgeted(_held(model, [CREEP_FORCE_N]), budget_s)
        stalled = False
        try:
            sol = solve_ivp(
                rhs,
                (0.0, t_final),
                np.asarray(CREEP_X0, float),
                method=method,
                rtol=1e-6,
                atol=1e-9,
                dense_output=True,
            )
            reached = t_final
        except _BudgetExhausted:
            stalled, reached, sol = True, rhs.state["t"], None
        entry: dict[str, Any] = {
            "method": method,
            "stalled": stalled,
            "reached_s": reached,
            "evals": rhs.state["evals"],
        }
        if sol is not None and reached > t_stop:
            t_eval = np.linspace(t_stop, reached, 400)
            xs = sol.sol(t_eval)
            entry["drift_m"] = float(abs(xs[2, -1] - xs[2, 0]))
            entry["max_speed_m_s"] = float(np.abs(xs[3]).max())
        out[label] = entry
    return out


class _ProtocolOnly:
    """A controller seen only through the Controller protocol (no ``linear_law``), so the
    simulator steps it from Python: the peer of the compiled closed loop."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.sample_time = inner.sample_time
        self.name = getattr(inner, "name", type(inner).__name__)

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t: float, y: Any) -> Any:
        return self.inner.step(t, y)

    def reset_batch(self, batch_size: int) -> None:
        self.inner.reset_batch(batch_size)

    def step_batch(self, t: float, Y: Any) -> Any:
        return self.inner.step_batch(t, Y)


def _threads() -> int | None:
    """numba's thread count for the parallel batch (None without numba)."""
    try:
        import numba
    except ImportError:
        return None
    return int(numba.get_num_threads())


def _cold_jit_seconds() -> float | None:
    """Compile time of the kernels from scratch [s]: a subprocess with an empty numba cache."""
    code = (
        "import time; t0 = time.perf_counter(); from plants import _compiled_pendulum as c; "
        "ok = c.warm_up() is not None; print(time.perf_counter() - t0 if ok else -1.0)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    seconds = float(out.stdout.strip().splitlines()[-1])
    return None if seconds < 0 else seconds


def _with_threads(n: int | None, fn: Callable[[], Any]) -> Any:
    """``fn()`` with numba's thread count set to ``n`` (restored after); as is without numba."""
    if n is None:
        return fn()
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        return fn()
    finally:
        numba.set_num_threads(before)


class _KernelClock:
    """Times the lane kernel inside :func:`plants.simulate_batch` (a diagnostic: the rest of
    the call is Python set-up and result assembly). Wraps the module attribute while active."""

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self._module: Any = None
        self._inner: Any = None

    def __enter__(self) -> _KernelClock:
        from plants import _compiled_closed_loop

        self._module = _compiled_closed_loop.kernels()
        if self._module is not None:
            inner = self._inner = self._module.closed_loop_lanes

            def timed(*args: Any) -> Any:
                t0 = time.perf_counter()
                try:
                    return inner(*args)
                finally:
                    self.seconds.append(time.perf_counter() - t0)

            self._module.closed_loop_lanes = timed
        return self

    def __exit__(self, *exc: object) -> None:
        if self._module is not None:
            self._module.closed_loop_lanes = self._inner


def _load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (None where the OS has none)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _physics_only(rig: Any, t_final: float, x0: Any, repeats: int, compiled: bool) -> float:
    """Median wall time of ``RigSimulation.advance`` over ``t_final`` in 10 ms chunks."""
    import plants

    chunks = round(t_final / 0.01)

    def go() -> None:
        sim = plants.RigSimulation(rig, x0=x0, compiled=compiled)
        for _ in range(chunks):
            sim.advance([0.0], 0.01)

    return _median_time(go, repeats)[0]


def run(
    *,
    t_final: float = 5.0,
    batch: int = 1000,
    batch_t_final: float = 1.0,
    long_batch_t_final: float = 10.0,
    repeats: int = 5,
    budget_s: float = 20.0,
    cold_jit: bool = False,
    unpinned_row: bool = True,
) -> dict[str, Any]:
    """Measure everything; returns a JSON-ready dict.

    ``unpinned_row``: where the library pinned numba's workers (its default), also time the
    goal's batch with them released to the OS (as ``FRICTIONLAB_PIN_THREADS=0`` would
    leave them; :func:`plants._thread_pinning.unpin_worker_threads`, pinned again after), a
    labelled extra row (``batch_unpinned``); the goal row keeps the library's default.
    """
    import plants
    from controllers.state_feedback import pendulum_lqr
    from plants import _compiled_pendulum, _thread_pinning

    load_before = _load_average()
    rig = plants.CartPendulum()
    design = pendulum_lqr(rig)
    ctrl = design.controller
    x0 = np.array([0.05, 0.0, 0.0, 0.0])

    # The JIT cost stays out of every timing below.
    warm_up_s = _compiled_pendulum.warm_up()
    jit = {
        "available": warm_up_s is not None,
        "warm_up_s": warm_up_s,
        "cache_hits": _compiled_pendulum.compile_cache_hits(),
        "cold_compile_s": _cold_jit_seconds() if cold_jit and warm_up_s is not None else None,
    }
    fast = "compiled" if jit["available"] else "reference: numba not installed"

    hidden = _ProtocolOnly(ctrl)

    def single(compiled: bool | None, controller: Any = ctrl) -> float:
        return _median_time(
            lambda: plants.simulate(rig, controller, t_final, x0=x0, compiled=compiled), repeats
        )[0]

    ours_s = single(None)
    python_ctrl_s = single(None, hidden)
    ref_s = single(False)
    physics_s = _physics_only(rig, t_final, x0, repeats, compiled=bool(jit["available"]))
    peer = _solve_ivp_closed_loop(rig, ctrl, t_final, x0, budget_s)
    rng = np.random.default_rng(0)
    fc = rng.uniform(1.0, 5.0, batch)
    X0 = np.zeros((batch, 4))
    X0[:, 0] = rng.uniform(-0.05, 0.05, batch)

    def params_array() -> Any:
        """The variants as a new CartPendulumParamsBatch (the documented Monte-Carlo path)."""
        return plants.CartPendulumParamsBatch.from_fields(
            rig.params, coulomb_force_n=fc, breakaway_force_n=1.3 * fc
        )

    def params_list() -> list[Any]:
        """The same variants as a new list of new dataclass instances."""
        return [
            dataclasses.replace(rig.params, coulomb_force_n=f, breakaway_force_n=1.3 * f)
            for f in fc.tolist()
        ]

    # Every timed repeat gets new parameter objects, built outside the timer: a Monte-Carlo
    # study samples new rigs for each batch, so neither the constants a params batch keeps
    # nor the list cache keyed on its elements' identity may carry over from one repeat.
    fresh_params = {"params batch": params_array, "list": params_list}

    def in_batch(
        compiled: bool | None,
        controller: Any = ctrl,
        t_final: float = batch_t_final,
        path: str = GOAL_PATH,
    ) -> tuple[float, Any]:
        return _median_time(
            lambda params: plants.simulate_batch(
                rig,
                t_final,
                controller=controller,
                params_batch=params,
                x0_batch=X0,
                compiled=compiled,
            ),
            repeats,
            fresh=fresh_params[path],
        )

    def clocked(fn: Callable[[], tuple[float, Any]]) -> tuple[float, Any, float | None]:
        """``fn()``'s median and result, and the lane kernel's median inside it [s]."""
        with _KernelClock() as clock:
            wall_s, out = fn()
        # The first call is the untimed warm-up of _median_time.
        inside = float(np.median(clock.seconds[1:])) if len(clock.seconds) > 1 else None
        return wall_s, out, inside

    # The goal's rows with the library's defaults: numba's workers pinned one to a CPU by
    # the first parallel batch where the library can (off with FRICTIONLAB_PIN_THREADS=0).
    batch_s, res, kernel_s = clocked(lambda: in_batch(None))
    pinned = _thread_pinning.pinned_cpus() if jit["available"] else None
    default_pinned = pinned is not None
    threads = _threads()
    one_thread = 1 if threads is not None and jit["available"] else None
    batch_1t_s, _, kernel_1t_s = clocked(lambda: _with_threads(one_thread, lambda: in_batch(None)))
    # Labelled extra rows (not the goal's): a 10x longer batch amortises the set-up; the list
    # path; the goal's batch with the workers released to the OS.
    long_s, _, long_kernel_s = clocked(lambda: in_batch(None, t_final=long_batch_t_final))
    long_1t_s, _, long_kernel_1t_s = clocked(
        lambda: _with_threads(one_thread, lambda: in_batch(None, t_final=long_batch_t_final))
    )
    list_s, _, list_kernel_s = clocked(lambda: in_batch(None, path="list"))
    unpinned: tuple[float, float | None] | None = None
    if unpinned_row and pinned is not None and _thread_pinning.unpin_worker_threads():
        try:
            unpinned_s, _, unpinned_kernel_s = clocked(lambda: in_batch(None))
            unpinned = (unpinned_s, unpinned_kernel_s)
        finally:
            _thread_pinning.pin_worker_threads(pinned)  # back to the library's default
    batch_py_s, res_py = in_batch(None, hidden)
    batch_ref_s, res_ref = in_batch(False)
    creep = _creep(plants.CartPendulum(input_form="force"), 3.0, budget_s)

    def row(
        method: str, trajectories: int, sim_s: float, wall_s: float, stalled: bool = False
    ) -> dict[str, Any]:
        return {
            "method": method,
            "trajectories": trajectories,
            "sim_s": sim_s,
            "wall_s": wall_s,
            "wall_s_p99": _P99.get(wall_s, wall_s),
            "cpu_s": _CPU.get(wall_s),
            "realtime_factor": sim_s / wall_s,
            "stalled": stalled,
        }

    loop = "compiled closed loop" if jit["available"] else fast
    lanes = "compiled closed loop, vectorised lanes" if jit["available"] else fast
    rows = [
        row(f"plants.simulate ({loop}; RK4 1 kHz, exact stick-slip)", 1, t_final, ours_s),
        row(
            "solve_ivp RK45 + sign() friction, ZOH restarts",
            1,
            peer["sim_s"],
            peer["wall_s"],
            peer["stalled"],
        ),
        row(f"plants.simulate ({fast} physics, Python controller)", 1, t_final, python_ctrl_s),
        row("plants.simulate (reference: pure Python)", 1, t_final, ref_s),
        row(f"RigSimulation.advance ({fast}; physics only)", 1, t_final, physics_s),
        row(
            f"plants.simulate_batch ({lanes}; B={batch}, goal row: a new {GOAL_PATH} each "
            f"repeat, workers {'pinned' if default_pinned else 'unpinned'}, "
            f"{threads or 1} threads)",
            batch,
            batch * batch_t_final,
            batch_s,
        ),
        row(
            f"plants.simulate_batch ({lanes}; B={batch}, 1 thread)",
            batch,
            batch * batch_t_final,
            batch_1t_s,
        ),
        row(
            f"plants.simulate_batch ({fast} physics, Python controller; B={batch})",
            batch,
            batch * batch_t_final,
            batch_py_s,
        ),
        row(
            f"plants.simulate_batch (reference; B={batch})",
            batch,
            batch * batch_t_final,
            batch_ref_s,
        ),
    ]
    long_label = f"B={batch} x {long_batch_t_final:g} s, extra row: set-up amortised"
    rows += [
        row(
            f"plants.simulate_batch ({lanes}; {long_label}, {threads or 1} threads)",
            batch,
            batch * long_batch_t_final,
            long_s,
        ),
        row(
            f"plants.simulate_batch ({lanes}; {long_label}, 1 thread)",
            batch,
            batch * long_batch_t_final,
            long_1t_s,
        ),
        row(
            f"plants.simulate_batch ({lanes}; B={batch}, extra row: a new list of "
            f"dataclasses each repeat, {threads or 1} threads)",
            batch,
            batch * batch_t_final,
            list_s,
        ),
    ]
    # Which rows are which: the parameter path, and whether numba's workers were pinned.
    for r in rows[5:9] + rows[9:11]:
        r["params_path"], r["pinned"] = GOAL_PATH, default_pinned
    rows[11]["params_path"], rows[11]["pinned"] = "list", default_pinned
    kernel_of = {5: kernel_s, 6: kernel_1t_s, 9: long_kernel_s, 10: long_kernel_1t_s}
    kernel_of[11] = list_kernel_s
    if unpinned is not None:
        rows.append(
            row(
                f"plants.simulate_batch ({lanes}; B={batch}, extra row: workers unpinned, "
                f"left to the OS as with FRICTIONLAB_PIN_THREADS=0, {threads or 1} threads)",
                batch,
                batch * batch_t_final,
                unpinned[0],
            )
        )
        rows[12]["params_path"], rows[12]["pinned"] = GOAL_PATH, False
        kernel_of[12] = unpinned[1]
        rows[12]["threads"] = threads or 1
    rows[11]["threads"] = threads or 1
    rows[5]["threads"] = rows[9]["threads"] = threads or 1
    rows[6]["threads"] = rows[10]["threads"] = 1
    steps_per_sim_s = 1.0 / 1e-3  # the 1 kHz physics rate
    # The lane kernel's share of each lane row's wall time, and what the threads buy.
    for i, inside in kernel_of.items():
        rows[i]["kernel_wall_s"] = inside
        rows[i]["kernel_share"] = None if inside is None else inside / rows[i]["wall_s"]
        cpu_s = rows[i]["cpu_s"]
        rows[i]["cpu_ns_per_step_per_trajectory"] = (
            None if cpu_s is None else 1e9 * cpu_s / (rows[i]["sim_s"] * steps_per_sim_s)
        )
    for multi, single_row in ((5, 6), (9, 10)):
        rows[multi]["one_thread_over_threads"] = rows[single_row]["wall_s"] / rows[multi]["wall_s"]
    peer_rate = rows[1]["realtime_factor"]
    for r in rows:
        r.setdefault("threads", 1)
        r["ratio_to_solve_ivp"] = r["realtime_factor"] / peer_rate
        r["ns_per_step_per_trajectory"] = 1e9 * r["wall_s"] / (r["sim_s"] * steps_per_sim_s)
        r["ns_per_step_per_core"] = r["ns_per_step_per_trajectory"] * r["threads"]
    goal_single, goal_batch = 1000.0, 1e5
    # The engines must agree (tested to 1e-10 in tests/plants/test_compiled_pendulum.py).
    batch_difference = float(
        max(np.max(np.abs(res.x - res_ref.x)), np.max(np.abs(res_py.x - res_ref.x)))
    )
    return {
        "benchmark": "simulate",
        "rig": "pendulum (voltage input, Coulomb 3 N, break-away 4 N), LQR at 100 Hz",
        "repeats": repeats,
        "rows": rows,
        "jit": jit,
        "speedup_single": ref_s / ours_s,
        "speedup_batch": batch_ref_s / batch_s,
        "speedup_compiled_loop_single": python_ctrl_s / ours_s,
        "speedup_compiled_loop_batch": batch_py_s / batch_s,
        # The lane kernel's share of the batch row (median over the same calls); the rest is
        # Python: building B rigs, stacking their constants, turning event rows into events.
        "batch_kernel_wall_s": kernel_s,
        "batch_kernel_ns_per_step_per_trajectory": None
        if kernel_s is None
        else 1e9 * kernel_s / (batch * batch_t_final * steps_per_sim_s),
        "threads": threads,
        # The goal row's parameter path and pinning (the library's defaults: the CPUs, None
        # if not pinned), and the extra row of the same batch with the workers unpinned
        # (None: not measured).
        "goal_params_path": GOAL_PATH,
        "goal_pinned": default_pinned,
        "pinned_cpus": pinned,
        "batch_unpinned": None
        if unpinned is None
        else {
            "wall_s": rows[12]["wall_s"],
            "wall_s_p99": rows[12]["wall_s_p99"],
            "kernel_wall_s": rows[12]["kernel_wall_s"],
            "over_default": rows[12]["wall_s"] / rows[5]["wall_s"],
        },
        "batch_list_over_params_batch": rows[11]["wall_s"] / rows[5]["wall_s"],
        "load_average_before": load_before,
        "load_average_after": _load_average(),
        "batch_max_state_difference": batch_difference,
        "peer_budget_s": budget_s,
        "peer_rhs_evaluations": peer["evals"],
        "batch_events_median": float(np.median([len(e) for e in res.events])),
        "creep": creep,
        "goals": {
            "single_realtime_factor": goal_single,
            "batch_aggregate_realtime_factor": goal_batch,
            "single_met": rows[0]["realtime_factor"] >= goal_single,
            "batch_met": rows[5]["realtime_factor"] >= goal_batch,
            "single_realtime_factor_measured": rows[0]["realtime_factor"],
            "batch_realtime_factor_measured": rows[5]["realtime_factor"],
            # ns per trajectory-step per core the batch goal needs on this many threads.
            "batch_ns_per_step_per_core_needed": 1e9
            / (goal_batch * steps_per_sim_s)
            * (threads or 1),
        },
    }


def _print_table(result: dict[str, Any]) -> None:
    print(
        f"simulate benchmark: {result['rig']}; medians of {result['repeats']} runs; numba "
        f"threads {result['threads']}; load average before {result['load_average_before']}, "
        f"after {result['load_average_after']}"
    )
    print(
        f"{'method':<80}{'traj':>6}{'sim s':>9}{'wall s':>10}{'p99 s':>10}{'x real time':>13}"
        f"{'ratio':>12}{'ns/step':>12}{'ns/core':>12}"
    )
    for r in result["rows"]:
        note = "  (stalled: wall budget spent)" if r["stalled"] else ""
        print(
            f"{r['method']:<80}{r['trajectories']:>6}{r['sim_s']:>9.2f}{r['wall_s']:>10.4f}"
            f"{r['wall_s_p99']:>10.4f}{r['realtime_factor']:>13.1f}"
            f"{r['ratio_to_solve_ivp']:>12.1f}{r['ns_per_step_per_trajectory']:>12.1f}"
            f"{r['ns_per_step_per_core']:>12.1f}{note}"
        )
    print(
        "ns/step: wall time per physics step per trajectory; ns/core: that times the threads "
        "(the cost on one core)"
    )
    jit = result["jit"]
    if jit["available"]:
        cold = jit["cold_compile_s"]
        cold_text = f"; compile from scratch {cold:.1f} s" if cold is not None else ""
        print(
            f"JIT (not in the timings): warm-up {jit['warm_up_s']:.2f} s "
            f"({jit['cache_hits']} kernel(s) from numba's disk cache){cold_text}; "
            f"compiled vs reference: x{result['speedup_single']:.1f} single, "
            f"x{result['speedup_batch']:.1f} batch (max state difference "
            f"{result['batch_max_state_difference']:.1e}); compiled loop vs Python "
            f"controller: x{result['speedup_compiled_loop_single']:.1f} single, "
            f"x{result['speedup_compiled_loop_batch']:.1f} batch on {result['threads']} "
            f"thread(s)"
        )
    else:
        print("numba not installed: both engines are the pure-Python reference")
    if result["batch_kernel_wall_s"] is not None:
        print(
            f"of the lane batch's {result['rows'][5]['wall_s'] * 1e3:.1f} ms, the kernel took "
            f"{result['batch_kernel_wall_s'] * 1e3:.1f} ms "
            f"({result['batch_kernel_ns_per_step_per_trajectory']:.1f} ns per step per "
            f"trajectory on {result['threads']} thread(s)); the rest is Python set-up"
        )
    workers = f"pinned to CPUs {result['pinned_cpus']}" if result["goal_pinned"] else "unpinned"
    print(
        f"goal row: parameters as a new {result['goal_params_path']} each repeat (built "
        f"outside the timer), numba's workers {workers} "
        f"(the library's default); a new list each repeat: "
        f"x{result['batch_list_over_params_batch']:.2f} its wall"
    )
    pin = result["batch_unpinned"]
    if pin is not None:
        kernel = (
            "" if pin["kernel_wall_s"] is None else f", kernel {pin['kernel_wall_s'] * 1e3:.1f} ms"
        )
        print(
            f"extra row, workers unpinned (FRICTIONLAB_PIN_THREADS=0): "
            f"{pin['wall_s'] * 1e3:.1f} ms (p99 {pin['wall_s_p99'] * 1e3:.1f}){kernel}, "
            f"x{pin['over_default']:.2f} the goal row's wall"
        )
    for r in result["rows"]:
        if r.get("kernel_share") is not None:
            ratio = r.get("one_thread_over_threads")
            scaling = "" if ratio is None else f"; 1 thread / {r['threads']} threads x{ratio:.2f}"
            print(
                f"  {r['method']}: kernel {r['kernel_wall_s'] * 1e3:.1f} ms "
                f"({100 * r['kernel_share']:.0f} % of the wall time){scaling}; CPU "
                f"{r['cpu_ns_per_step_per_trajectory']:.1f} ns per step per trajectory (all "
                f"threads: wall x threads above it means the threads lacked cores)"
            )
    c = result["creep"]
    print(f"stick phase: the cart stops at {c['t_stop_s']:.3f} s and must stay put to 3 s")
    for label in ("ours", "solve_ivp_sign", "solve_ivp_tanh_1e-4"):
        e = c[label]
        if "drift_m" in e:
            text = f"drift {e['drift_m']:.3g} m, max speed {e['max_speed_m_s']:.3g} m/s"
        else:
            text = "no result in the stick phase"
        stall = f" (stalled at t = {e['reached_s']:.4f} s)" if e["stalled"] else ""
        print(f"  {label:<22}{text}{stall}")
    g = result["goals"]
    print(
        f"goals: single >= {g['single_realtime_factor']:.0f}x real time: "
        f"{'met' if g['single_met'] else 'NOT met'} ({g['single_realtime_factor_measured']:.0f}x); "
        f"batch aggregate >= {g['batch_aggregate_realtime_factor']:.0e}x: "
        f"{'met' if g['batch_met'] else 'NOT met'} ({g['batch_realtime_factor_measured']:.0f}x; "
        f"needs {g['batch_ns_per_step_per_core_needed']:.0f} ns per step per core on "
        f"{result['threads']} thread(s))"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a table (or JSON with ``--json``)."""
    parser = argparse.ArgumentParser(prog="bench simulate", description=__doc__.split("\n")[0])
    parser.add_argument("--t-final", type=float, default=5.0, help="single run length [s]")
    parser.add_argument("--batch", type=int, default=1000, help="batch size")
    parser.add_argument("--batch-t-final", type=float, default=1.0, help="batch run length [s]")
    parser.add_argument(
        "--long-batch-t-final",
        type=float,
        default=10.0,
        help="run length of the extra, set-up-amortising batch rows [s]",
    )
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (median)")
    parser.add_argument(
        "--peer-budget", type=float, default=20.0, help="wall-time budget of each solve_ivp run [s]"
    )
    parser.add_argument(
        "--cold-jit",
        action="store_true",
        help="also time a compile of the kernels from scratch (subprocess, empty numba cache)",
    )
    parser.add_argument(
        "--no-unpinned-row",
        action="store_true",
        help="skip the extra row with numba's workers unpinned (the goal row always keeps "
        "the library's default: pinned where it can)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    if args.batch < 1 or args.repeats < 1:
        parser.error("--batch and --repeats must be >= 1")
    if min(args.t_final, args.batch_t_final, args.long_batch_t_final, args.peer_budget) <= 0:
        parser.error(
            "--t-final, --batch-t-final, --long-batch-t-final and --peer-budget must be > 0"
        )
    result = run(
        t_final=args.t_final,
        batch=args.batch,
        batch_t_final=args.batch_t_final,
        long_batch_t_final=args.long_batch_t_final,
        repeats=args.repeats,
        budget_s=args.peer_budget,
        cold_jit=args.cold_jit,
        unpinned_row=not args.no_unpinned_row,
    )
    if args.json:
        from frictionlab.output import print_json

        print_json(result)
    else:
        _print_table(result)
    return 0
