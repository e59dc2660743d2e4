"""The H∞ benchmark's numbers are right, not just printed (one small random plant)."""

from __future__ import annotations

import json

from frictionlab.benchmarks.hinf import main
from tests.solver_tolerances import tol


def test_benchmark_json_reports_certified_agreeing_designs(capsys) -> None:
    assert main(["--json", "--orders", "4", "--seeds", "1", "--no-textbook"]) == 0
    result = json.loads(capsys.readouterr().out)
    (row,) = result["rows"]
    assert row["order"] == 4 and row["lmi_certified"] and row["riccati_certified"]
    assert abs(row["gamma_rel_lmi_vs_riccati"]) <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
    assert row["lmi_gamma_certified"] <= row["lmi_gamma_opt"] * (1 + 2 * row["lmi_backoff"]) * (
        1 + tol("CLARABEL", "certificate_rel")
    )
    (summary,) = result["summary"]
    assert summary["cert_lmi"] == 1.0 and summary["cases"] == 1
    assert summary["lmi_compile_ms"] > 0 and summary["lmi_solve_ms"] > 0
    if result["slicot_available"]:
        ratio = summary["lmi_wall_ms"] / summary["slicot_wall_ms"]
        assert summary["lmi_over_slicot_time"] == ratio
