"""One study task, or a chunk of them, from parameters to a result row.

A chunk holds runs of one controller at one design point. When that controller can step a whole
batch (``step_batch``) and the scenario has no sensor noise, the chunk is simulated as one
vectorised run (:func:`plants.simulate_batch`); otherwise run by run (:func:`plants.simulate`)
with each run's own noise seed, so any task re-run alone gives the same row.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from frictionlab.study import metrics as metric_functions
from frictionlab.study.registry import BuiltController, build
from frictionlab.study.spec import StudySpec
from frictionlab.study.tasks import Task

_log = logging.getLogger(__name__)

#: The state each rig's position metrics are computed on.
POSITION_STATE = {"pendulum": "x", "macha": "x", "tora": "e"}


def base_row(task: Task) -> dict[str, Any]:
    """The identifying columns of a task's row."""
    row: dict[str, Any] = {
        "task_id": task.task_id,
        "controller": task.controller,
        "kind": task.kind,
        "noise_seed": task.noise_seed,
        "status": "ok",
        "error": None,
    }
    row.update({f"design.{k}": v for k, v in task.design.items()})
    row.update({f"param.{k}": v for k, v in task.parameters.items()})
    return row


def _rig(spec: StudySpec, parameters: Mapping[str, Any]) -> Any:
    import plants

    nominal = plants.get_rig(spec.rig)
    return nominal.with_params(**parameters) if parameters else nominal


def _x0(spec: StudySpec, rig: Any) -> np.ndarray:
    if spec.scenario.x0 is None:
        return np.asarray(rig.default_x0, dtype=float)
    x0 = np.asarray(spec.scenario.x0, dtype=float)
    if x0.shape != (rig.n_states,):
        raise ValueError(
            f"scenario.x0 must have {rig.n_states} entries for {spec.rig} "
            f"({', '.join(rig.state_names)}); got {x0.size}"
        )
    return x0


def _disturbance(spec: StudySpec, rig: Any) -> Any:
    level = spec.scenario.disturbance_force_n
    if rig.n_disturbances == 0 or level == 0.0:
        return None
    if spec.rig == "tora":
        return rig.exosystem_disturbance(amplitude_n=level)
    return np.full(rig.n_disturbances, level)


def _record(
    spec: StudySpec, rig: Any, t: np.ndarray, x: np.ndarray, u: np.ndarray, built: BuiltController
) -> dict[str, Any]:
    position = x[:, rig.state_names.index(POSITION_STATE[spec.rig])]
    limited = [
        (x[:, rig.state_names.index(name)], lo, hi) for name, (lo, hi) in rig.state_limits.items()
    ]
    extras = dict(built.extras)
    stats = getattr(built.controller, "statistics", None)
    if callable(stats):
        try:
            extras["mpc_solve_p99_us"] = float(stats().p99_us)
        except (AttributeError, TypeError, ValueError):
            pass
    reference = spec.scenario.reference if built.target is None else built.target
    record = {
        "t": t,
        "position": position,
        "reference": reference,
        "u": u,
        "limited": limited,
        "extras": extras,
    }
    out: dict[str, Any] = {}
    for name in spec.metrics:
        value = metric_functions.METRICS[name](record)
        out[name] = float(value) if math.isfinite(value) else None
    return out


def run_task(spec: StudySpec, task: Task) -> dict[str, Any]:
    """Simulate one task and return its row (``status="failed"`` with the error if it raises)."""
    import plants

    row = base_row(task)
    start = time.perf_counter()
    try:
        built = build(spec.rig, task.kind, task.design)
        rig = _rig(spec, task.parameters)
        built.controller.reset()
        traj = plants.simulate(
            rig,
            built.controller,
            spec.scenario.t_final_s,
            x0=_x0(spec, rig),
            dt=spec.scenario.dt_s,
            disturbance=_disturbance(spec, rig),
            sensors="default" if spec.scenario.noise else "ideal",
            seed=task.noise_seed,
        )
        row.update(_record(spec, rig, traj.t, traj.x, traj.u, built))
    except Exception as exc:  # a failed run is a result row, never a lost task
        _log.info("task %s failed: %s", task.task_id, exc)
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _run_batch(
    spec: StudySpec, tasks: Sequence[Task], built: BuiltController
) -> list[dict[str, Any]]:
    import plants

    start = time.perf_counter()
    rigs = [_rig(spec, t.parameters) for t in tasks]
    nominal = rigs[0]
    batch = plants.simulate_batch(
        nominal,
        spec.scenario.t_final_s,
        controller=built.controller,
        params_batch=[r.params for r in rigs],
        x0_batch=np.stack([_x0(spec, r) for r in rigs]),
        dt=spec.scenario.dt_s,
        disturbance=_disturbance(spec, nominal),
        sensors="ideal",
    )
    per_task = (time.perf_counter() - start) / len(tasks)
    rows = []
    for i, task in enumerate(tasks):
        row = base_row(task)
        row.update(_record(spec, rigs[i], batch.t, batch.x[i], batch.u[i], built))
        row["wall_time_s"] = per_task
        rows.append(row)
    return rows


def run_chunk(spec: StudySpec, tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Run a chunk of tasks (one controller and design point), batched where possible."""
    if not tasks:
        return []
    first = tasks[0]
    batchable = False
    try:
        built = build(spec.rig, first.kind, first.design)
        batchable = (
            not spec.scenario.noise and hasattr(built.controller, "step_batch") and len(tasks) > 1
        )
    except Exception as exc:  # the design step failed: every run of the chunk fails with it
        _log.info("design for %s failed: %s", first.task_id, exc)
        message = f"{type(exc).__name__}: {exc}"
        return [
            {**base_row(t), "status": "failed", "error": message, "wall_time_s": 0.0} for t in tasks
        ]
    if batchable:
        try:
            return _run_batch(spec, tasks, built)
        except Exception as exc:
            _log.warning("batch of %d failed (%s); running task by task", len(tasks), exc)
    return [run_task(spec, t) for t in tasks]
