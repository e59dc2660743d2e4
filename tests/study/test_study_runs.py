"""Studies end to end on the real pendulum model: every executor gives the same rows, resume
runs only what is missing, failures are rows, bad specs and schedulers fail before any task."""

from __future__ import annotations

import dataclasses
import time

import pytest

from frictionlab.study.errors import SchedulerUnreachable, SpecError
from frictionlab.study.execute import execute
from frictionlab.study.runner import run_chunk, run_task
from frictionlab.study.spec import parse_spec
from frictionlab.study.store import ResultStore
from frictionlab.study.tasks import expand

pytest.importorskip("pyarrow", reason="pyarrow (the 'study' extra) writes the results table")

METRICS = ["limit_cycle_pp_m", "static_error_m", "peak_input", "constraint_violations"]


def _spec(runs: int = 4, **scenario):
    return parse_spec(
        {
            "study": {"name": "t", "rig": "pendulum", "runs": runs, "seed": 5},
            "scenario": {"t_final_s": 1.0, "x0": [0.05, 0.0, 0.0, 0.0], "noise": False, **scenario},
            "parameters": {
                "coulomb_force_n": {"dist": "uniform", "low": 1.0, "high": 3.0},
                "breakaway_force_n": 3.5,
            },
            "controllers": [{"name": "lqr", "kind": "pendulum-lqr"}],
            "metrics": {"names": METRICS},
        }
    )


def _rows(spec, **kwargs):
    rows = []
    execute(spec, list(expand(spec)), runner=run_chunk, on_rows=rows.extend, **kwargs)
    return {r["task_id"]: r for r in rows}


def _same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        for m in METRICS:
            assert a[key][m] == pytest.approx(b[key][m], rel=1e-9, abs=1e-12), (key, m)


def test_spec_checks_rig_parameters_and_kinds_from_the_real_packages() -> None:
    with pytest.raises(SpecError, match="coulomb_force"):
        parse_spec(
            {
                "study": {"rig": "pendulum"},
                "parameters": {"coulomb_forse_n": 1.0},
                "controllers": [{"kind": "pendulum-lqr"}],
            }
        )
    with pytest.raises(SpecError, match="unknown controller kind"):
        parse_spec({"study": {"rig": "pendulum"}, "controllers": [{"kind": "macha-sliding-mode"}]})


def test_batched_serial_pool_and_task_alone_agree() -> None:
    spec = _spec()
    batched = _rows(spec, chunk_size=4)
    one_by_one = _rows(spec, chunk_size=1)
    pool = _rows(spec, workers=2, chunk_size=2)
    _same(batched, one_by_one)
    _same(batched, pool)
    task = next(iter(expand(spec)))
    alone = run_task(spec, task)
    assert alone["limit_cycle_pp_m"] == pytest.approx(batched[task.task_id]["limit_cycle_pp_m"])
    # Friction makes a difference: runs with other Coulomb levels end differently.
    assert len({round(r["static_error_m"], 9) for r in batched.values()}) == len(batched)
    assert all(r["status"] == "ok" and r["constraint_violations"] == 0 for r in batched.values())


def test_dask_local_cluster_gives_the_same_rows() -> None:
    distributed = pytest.importorskip("distributed", reason="dask.distributed (study extra)")
    spec = _spec()
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = _rows(spec, client=client, chunk_size=2)
    _same(on_dask, _rows(spec, chunk_size=4))


def test_resume_runs_only_missing_tasks(tmp_path) -> None:
    spec = _spec(runs=3)
    tasks = list(expand(spec))
    store = ResultStore(tmp_path, spec, n_tasks=len(tasks), flush_every=1)
    execute(spec, tasks[:2], runner=run_chunk, on_rows=store.add_many)
    store.flush()
    resumed = ResultStore(tmp_path, spec, n_tasks=len(tasks))
    todo = [t for t in tasks if t.task_id not in resumed.finished_ids()]
    assert [t.task_id for t in todo] == [tasks[2].task_id]
    execute(spec, todo, runner=run_chunk, on_rows=resumed.add_many)
    resumed.flush()
    assert {r["task_id"] for r in resumed.read()} == {t.task_id for t in tasks}


def test_a_failing_run_is_recorded_with_its_error() -> None:
    # parse_spec refuses a wrong-length x0 (test_spec_rig_checks.py); put one in behind its
    # back so every run fails in the runner, which must still return a row per task.
    spec = _spec(runs=2)
    spec = dataclasses.replace(spec, scenario=dataclasses.replace(spec.scenario, x0=(0.05, 0.0)))
    rows = _rows(spec, chunk_size=2)
    assert all(r["status"] == "failed" and "x0" in r["error"] for r in rows.values())
    assert all(r.get("limit_cycle_pp_m") is None for r in rows.values())


def test_unreachable_scheduler_fails_fast_before_any_task() -> None:
    pytest.importorskip("distributed", reason="dask.distributed (study extra)")
    spec = _spec(runs=1)
    started = time.monotonic()
    with pytest.raises(SchedulerUnreachable, match=r"127\.0\.0\.1:9"):
        execute(
            spec,
            list(expand(spec)),
            runner=run_chunk,
            scheduler="tcp://127.0.0.1:9",
            scheduler_timeout_s=2.0,
        )
    assert time.monotonic() - started < 30  # bounded by the connect timeout, not a hang


def test_friction_weight_sweep_trades_bandwidth_for_friction_rejection() -> None:
    """The paper's trade-off: a heavier cart-force weight W_f lowers the achievable θ (γ)."""
    spec = parse_spec(
        {
            "study": {"name": "sweep", "rig": "pendulum", "runs": 1},
            "scenario": {"t_final_s": 0.5, "x0": [0.02, 0.0, 0.0, 0.0], "noise": False},
            "controllers": [
                {
                    "kind": "pendulum-hinf",
                    "options": {
                        "design": "combined",
                        "combined_force_weight_n": {"grid": [0.1, 3.0]},
                    },
                }
            ],
            "metrics": {"names": ["gamma", "peak_input"]},
        }
    )
    rows = _rows(spec)
    light, heavy = (rows[f"pendulum-hinf/d{i}/p0/r0"] for i in (0, 1))
    assert light["status"] == heavy["status"] == "ok"
    assert light["design.combined_force_weight_n"] == 0.1
    assert 0.0 < heavy["gamma"] < light["gamma"]


def test_noise_scenario_really_adds_sensor_noise_and_seeds_repeat_it() -> None:
    quiet = _rows(_spec(runs=2), chunk_size=1)
    noisy = _rows(_spec(runs=2, noise=True), chunk_size=1)
    again = _rows(_spec(runs=2, noise=True), chunk_size=2)  # chunked differently: same rows
    _same(noisy, again)
    for key in quiet:
        assert noisy[key]["peak_input"] != pytest.approx(quiet[key]["peak_input"], rel=1e-9)
