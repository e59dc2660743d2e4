"""The H∞ benchmark's numbers are right, not just printed (one small random plant)."""

from __future__ import annotations

import json

import pytest

from frictionlab.benchmarks.hinf import main, run
from tests.solver_tolerances import tol


def test_benchmark_json_reports_certified_agreeing_designs(capsys) -> None:
    assert main(["--json", "--orders", "4", "--seeds", "1", "--no-textbook", "--repeats", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    (row,) = result["rows"]
    assert row["order"] == 4 and row["lmi_certified"] and row["riccati_certified"]
    assert abs(row["gamma_rel_lmi_vs_riccati"]) <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
    assert row["lmi_gamma_certified"] <= row["lmi_gamma_opt"] * (1 + 2 * row["lmi_backoff"]) * (
        1 + tol("CLARABEL", "certificate_rel")
    )
    # Cold compiles the level and rebuild problems; warm repeats reuse them and agree.
    assert row["lmi_cold_problems_compiled"] == 2
    assert row["lmi_warm_problems_compiled"] == [0, 0]
    for gamma in row["lmi_warm_gamma_opt"]:
        assert gamma == pytest.approx(row["lmi_gamma_opt"], rel=tol("CLARABEL", "gamma_rel"))
    assert len(row["lmi_warm_wall_s"]) == 2
    if result["slicot_available"]:
        assert len(row["slicot_wall_s"]) == 2
    (summary,) = result["summary"]
    assert summary["cert_lmi"] == 1.0 and summary["cases"] == 1
    assert summary["lmi_cold_compile_ms"] > 0 and summary["lmi_cold_solve_ms"] > 0
    assert summary["lmi_warm_solve_ms"] > 0
    assert summary["lmi_warm_wall_p99_ms"] >= summary["lmi_warm_wall_ms"]
    if result["slicot_available"]:
        warm = summary["lmi_warm_wall_ms"] / summary["slicot_wall_ms"]
        cold = summary["lmi_cold_wall_ms"] / summary["slicot_wall_ms"]
        assert summary["lmi_warm_over_slicot_time"] == pytest.approx(warm, rel=1e-12)
        assert summary["lmi_cold_over_slicot_time"] == pytest.approx(cold, rel=1e-12)


def test_benchmark_rejects_a_bad_repeat_count() -> None:
    with pytest.raises(ValueError, match="repeats"):
        run(orders=(4,), seeds=1, textbook=False, repeats=0)
