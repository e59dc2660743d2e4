"""The MACHA reproduction: the paper's scenarios on our model, within the paper's tolerances."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from controllers import FilteredStep, MachaSlidingMode, VariableRho
from frictionlab.reproductions import macha


@pytest.fixture(scope="module")
def quick_run() -> dict[str, Any]:
    artifacts: dict[str, Any] = {}
    result = macha.run(quick=True, artifacts=artifacts)
    result["_artifacts"] = artifacts
    return result


def test_friction_calibration_inverts_the_dead_band() -> None:
    ref = FilteredStep(1.1, 1.9, 1.5)
    for eps in (0.003, 0.015):
        fs = macha.breakaway_for_static_error(eps)
        assert MachaSlidingMode(ref).dead_band_m(fs) == pytest.approx(eps, rel=1e-9)
    # Hand value: 2.86·(5·0.003 + 0.52·10·0.003/(10·0.003 + 0.5)) = 0.12708 N.
    assert macha.breakaway_for_static_error(0.003) == pytest.approx(0.127081, rel=1e-5)


def test_sliding_mode_simulation_within_the_papers_tolerances(quick_run: dict[str, Any]) -> None:
    smc = quick_run["smc"]
    assert smc["static_error_mm"] <= 3.0  # paper: ≈ 3 mm
    assert smc["beam_peak_rad"] == pytest.approx(0.17, rel=0.25)  # paper: 0.17 rad
    assert smc["force_peak_n"] <= 350.0  # paper's limit (its peak: 200 N)
    assert quick_run["smc_variable_rho"]["static_error_mm"] <= 3.0


def test_experiment_like_case_sticks_inside_the_dead_bands(quick_run: dict[str, Any]) -> None:
    ex, fr = quick_run["experiment"], quick_run["friction"]
    fixed, variable = ex["smc"]["static_error_mm"], ex["smc_variable_rho"]["static_error_mm"]
    # Stiction leaves an error, and a stuck, settled cart is inside its dead band.
    assert 1.0 < fixed <= fr["experiment_fixed_rho_dead_band_mm"] + 1e-6
    assert 1.0 < variable <= fr["experiment_variable_rho_dead_band_mm"] + 1e-6
    assert fr["experiment_variable_rho_dead_band_mm"] < fr["experiment_fixed_rho_dead_band_mm"]
    ref = FilteredStep(0.22, 1.22, 1.5)
    fs = fr["experiment_cart_breakaway_n"]
    cart_only = MachaSlidingMode(ref, variable_rho=VariableRho()).dead_band_m(fs) * 1e3
    band = fr["experiment_variable_rho_dead_band_mm"]
    assert cart_only < band < cart_only * 1.2  # the beam's stiction widens it a little


def test_adaptive_learns_and_approaches(quick_run: dict[str, Any]) -> None:
    traj = quick_run["_artifacts"]["adaptive"]
    target = 1.9
    err = np.abs(target - traj.x[:, 0])
    assert err[-1] < 0.5 * err[int(5.0 / 0.01)]  # still closing in
    assert quick_run["adaptive"]["fs_estimate_final"] > 0.0  # the estimate moved from zero
    assert quick_run["adaptive"]["beam_peak_rad"] < 0.5


def test_adaptive_improves_from_command_to_command(quick_run: dict[str, Any]) -> None:
    errors = quick_run["adaptive_varying_commands"]["plateau_errors_mm"]
    assert len(errors) == 4  # 40 s of 10 s plateaus in the quick run
    assert all(b < a for a, b in itertools.pairwise(errors))
    traj = quick_run["_artifacts"]["adaptive_varying_commands"]
    assert traj.t[-1] == pytest.approx(40.0)


def test_artifacts_and_comparison(quick_run: dict[str, Any]) -> None:
    assert set(quick_run["_artifacts"]) == {
        "adaptive_varying_commands",
        "smc",
        "smc_variable_rho",
        "adaptive",
        "experiment_smc",
        "experiment_smc_variable_rho",
    }
    rows = quick_run["comparison"]
    assert len(rows) >= 8
    for row in rows:
        assert set(row) == {"quantity", "paper", "ours", "unit", "holds", "note"}
        assert row["holds"] in (True, False, None) and row["note"]
    assert rows[0]["holds"] is True and rows[1]["holds"] is True


def _full_length(result: dict[str, Any], plateau_errors_mm: list[float]) -> dict[str, Any]:
    """The quick result re-judged as a full run with the given plateau errors [mm]."""
    r = dict(result, quick=False)
    r["adaptive_varying_commands"] = dict(
        result["adaptive_varying_commands"], plateau_errors_mm=plateau_errors_mm
    )
    return r


def test_zero_static_error_rows_need_the_error_inside_the_band(quick_run: dict[str, Any]) -> None:
    # The full run's plateau errors (reproduce macha --json, 2026-12): falling, but 56 mm off at
    # the end. "Zero static error" is within ZERO_STATIC_ERROR_BAND_MM (1 mm), not "halved".
    full = [166.0, 131.2, 122.4, 110.0, 98.7, 87.8, 85.4, 68.4, 56.2]
    band = macha.ZERO_STATIC_ERROR_BAND_MM
    assert band == 1.0

    def varying_row(errors: list[float]) -> dict[str, Any]:
        rows = macha._comparison(_full_length(quick_run, errors))
        return next(r for r in rows if r["quantity"].startswith("adaptive, varying commands"))

    row = varying_row(full)
    assert row["holds"] is False and row["paper"] == "zero static error"
    assert "1 mm" in row["note"] and "far from zero" in row["note"]
    assert varying_row([*full[:-1], 0.8])["holds"] is True
    assert varying_row([*full[:-1], 1.2])["holds"] is False
    plain = next(
        r for r in quick_run["comparison"] if r["quantity"] == "adaptive (simulation): static error"
    )
    assert plain["holds"] is (quick_run["adaptive"]["static_error_mm"] <= band)
