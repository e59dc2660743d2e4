"""Run metrics against hand-computed values; the Parquet store's resume and failure rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frictionlab.study import metrics
from frictionlab.study.errors import ResumeMismatch
from frictionlab.study.spec import parse_spec
from frictionlab.study.store import ResultStore
from frictionlab.study.summary import summarize

pytest.importorskip("pyarrow", reason="pyarrow (the 'study' extra) writes the results table")


def test_limit_cycle_metrics_of_a_known_sine() -> None:
    t = np.linspace(0.0, 10.0, 10001)
    x = 0.5 + 0.02 * np.sin(2 * np.pi * 0.8 * t)  # 40 mm peak to peak, 1.25 s period
    assert metrics.peak_to_peak(t, x) == pytest.approx(0.04, rel=1e-4)
    assert metrics.oscillation_period(t, x) == pytest.approx(1.25, rel=1e-3)
    whole_periods = 0.5 + 0.02 * np.sin(2 * np.pi * 1.0 * t)  # the 3 s tail holds 3 periods
    assert metrics.static_error(t, whole_periods, 0.49) == pytest.approx(0.01, abs=1e-5)
    assert math.isnan(metrics.oscillation_period(t, np.full_like(t, 0.3)))
    assert metrics.limit_violations([-2, 0, 1, 3], -1, 2) == 2


def _spec(name: str = "s"):
    return parse_spec(
        {"study": {"name": name, "rig": "r"}, "controllers": [{"kind": "k"}]},
        rig_parameter_names=[],
        controller_options={"k": ["g"]},
        metric_names=["m"],
    )


def test_store_resumes_and_keeps_failures(tmp_path) -> None:
    store = ResultStore(tmp_path, _spec(), n_tasks=3, flush_every=2)
    store.add({"task_id": "a", "controller": "k", "status": "ok", "m": 1.0, "design.g": 1.0})
    store.add({"task_id": "b", "controller": "k", "status": "failed", "error": "boom"})
    store.add({"task_id": "c", "controller": "k", "status": "ok", "m": 3.0, "design.g": 2.0})
    store.flush()
    again = ResultStore(tmp_path, _spec(), n_tasks=3)
    assert again.finished_ids() == {"a", "c"}
    assert again.finished_ids(include_failed=True) == {"a", "b", "c"}
    rows = {r["task_id"]: r for r in again.read()}
    assert rows["b"]["error"] == "boom" and rows["a"]["m"] == 1.0
    summary = summarize(list(rows.values()), ["m"])
    assert summary.n_failed == 1 and summary.worst[0].task_id == "c"
    assert summary.tradeoffs["k:g"]["m"] == [(1.0, 1.0), (2.0, 3.0)]


def test_store_refuses_another_study(tmp_path) -> None:
    ResultStore(tmp_path, _spec("one"), n_tasks=1)
    with pytest.raises(ResumeMismatch):
        ResultStore(tmp_path, _spec("two"), n_tasks=1)
