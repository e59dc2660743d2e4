"""The H∞ benchmark's numbers are right, not just printed (one small random plant; discrete
section: SGC7 and one random plant, ZOH-sampled)."""

from __future__ import annotations

import json

import pytest

from frictionlab.benchmarks.hinf import main, run
from frictionlab.benchmarks.hinf_discrete import run_discrete
from tests.solver_tolerances import tol


def test_benchmark_json_reports_certified_agreeing_designs(capsys) -> None:
    assert main(["--json", "--orders", "4", "--seeds", "1", "--no-textbook", "--repeats", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert "discrete" not in result  # opt-in only: the default run is unchanged
    (row,) = result["rows"]
    assert row["order"] == 4 and row["lmi_certified"] and row["riccati_certified"]
    # The solver's level (not a bound) agrees too: it is the re-centred solve's, which its
    # X, Y prove (checked below).
    assert abs(row["gamma_rel_lmi_vs_riccati"]) <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
    assert row["lmi_gamma_certified"] <= row["lmi_gamma_opt"] * (1 + 2 * row["lmi_backoff"]) * (
        1 + tol("CLARABEL", "certificate_rel")
    )
    # The proven level and the certified closed loop are upper bounds on the Riccati optimum;
    # the proven level is the solver's or above it.
    assert row["lmi_gamma_proven"] >= row["lmi_gamma_opt"]
    assert row["gamma_rel_proven_vs_riccati"] >= -1e-9
    assert row["gamma_rel_certified_vs_riccati"] >= -1e-9
    assert row["gamma_rel_proven_vs_riccati"] <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
    if result["slicot_available"] and row["slicot_certified"]:
        # SLICOT's claim is believed only with its certificate: then it cannot beat the optimum
        # (on this plant SB10AD claims 9% below it and its controller's norm is 20% above).
        assert row["gamma_rel_slicot_vs_riccati"] >= -1e-6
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
    assert summary["gamma_rel_proven_max"] == pytest.approx(
        abs(row["gamma_rel_proven_vs_riccati"]), rel=1e-12
    )
    assert summary["gamma_rel_certified_max"] == pytest.approx(
        abs(row["gamma_rel_certified_vs_riccati"]), rel=1e-12
    )
    if result["slicot_available"]:
        warm = summary["lmi_warm_wall_ms"] / summary["slicot_wall_ms"]
        cold = summary["lmi_cold_wall_ms"] / summary["slicot_wall_ms"]
        assert summary["lmi_warm_over_slicot_time"] == pytest.approx(warm, rel=1e-12)
        assert summary["lmi_cold_over_slicot_time"] == pytest.approx(cold, rel=1e-12)


def test_benchmark_rejects_a_bad_repeat_count() -> None:
    with pytest.raises(ValueError, match="repeats"):
        run(orders=(4,), seeds=1, textbook=False, repeats=0)
    with pytest.raises(ValueError, match="repeats"):
        run_discrete(orders=(4,), seeds=1, textbook=False, repeats=0)


def test_discrete_section_reports_certified_agreeing_designs(capsys) -> None:
    """Three independent discrete H∞ answers (discrete bounded-real-lemma LMI, Riccati through
    the bilinear map, SLICOT SB10DD's discrete Riccati equations) agree, and every controller's
    recomputed closed-loop norm meets the level its method claims; H2 LMI meets the DARE."""
    args = ["--json", "--discrete-only", "--discrete-orders", "4", "--seeds", "1"]
    assert main([*args, "--repeats", "1"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["rows"] == [] and result["summary"] == []
    section = result["discrete"]
    assert section["random_sample_time_s"] == 0.1 and section["sgc7_sample_time_s"] == 0.05
    rows = {r["case"]: r for r in section["rows"]}
    assert set(rows) == {"SGC7-zoh", "rand4-0-zoh"}
    # The ZOH sample of SGC7 is a different plant from the continuous one (γ ≈ 9.508): its
    # optimum by both of our paths and SLICOT's is 9.4812 (measured; three methods agree).
    assert rows["SGC7-zoh"]["riccati_gamma_opt"] == pytest.approx(9.4812, abs=1e-3)
    for row in rows.values():
        assert row["lmi_certified"] and row["riccati_certified"]
        # The Riccati level is the infimum: no certified controller beats it.
        assert row["lmi_gamma_certified"] >= row["riccati_gamma_opt"] * (1 - 1e-9)
        # The level its X, Y prove (discrete projected LMIs, re-checked) is an upper bound too.
        assert row["lmi_gamma_proven"] >= row["lmi_gamma_opt"]
        assert row["gamma_rel_proven_vs_riccati"] >= -1e-9
        assert row["gamma_rel_proven_vs_riccati"] <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
        assert abs(row["gamma_rel_lmi_vs_riccati"]) <= tol("CLARABEL", "gamma_lmi_vs_riccati_rel")
        assert row["lmi_cold_problems_compiled"] == 2 and row["lmi_warm_problems_compiled"] == [0]
        assert row["h2_lmi_certified"] and row["h2_riccati_certified"]
        assert abs(row["h2_rel_lmi_vs_riccati"]) <= tol("CLARABEL", "h2_rel")
        assert row["h2_lmi_certified_norm"] >= row["h2_riccati_opt"] * (1 - 1e-9)
        if result["slicot_available"]:
            # SLICOT's γ is its own controller's recomputed norm, so it cannot beat the optimum.
            assert row["slicot_certified"]
            assert row["slicot_gamma_certified"] >= row["riccati_gamma_opt"] * (1 - 1e-9)
            assert row["gamma_rel_slicot_vs_riccati"] <= tol(
                "SLICOT", "gamma_certified_vs_riccati_rel"
            )
    # SB10DD "succeeds" below the SGC7 optimum with destabilising controllers; the search saw it.
    if result["slicot_available"]:
        assert rows["SGC7-zoh"]["slicot_false_successes"] > 0
    summary = {s["group"]: s for s in section["summary"]}
    assert set(summary) == {"SGC7-zoh", "random n=4"}
    for s in summary.values():
        assert s["cert_lmi"] == s["cert_riccati"] == 1.0
        assert s["cert_h2_lmi"] == s["cert_h2_riccati"] == 1.0
        assert s["lmi_warm_wall_p99_ms"] >= s["lmi_warm_wall_ms"] > 0
        assert s["h2_lmi_over_riccati_time"] == pytest.approx(
            s["h2_lmi_wall_ms"] / s["h2_riccati_wall_ms"], rel=1e-12
        )
        if result["slicot_available"]:
            assert s["cert_slicot"] == 1.0
            assert 0 < s["slicot_sb10dd_ms"] < s["slicot_wall_ms"]  # the search includes checks
            assert s["lmi_warm_over_slicot_time"] == pytest.approx(
                s["lmi_warm_wall_ms"] / s["slicot_wall_ms"], rel=1e-12
            )
