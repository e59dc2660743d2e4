"""The TORA reproduction: eigenvalues, regulator equations on the plant, Figs. 10-11 runs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import plants
from controllers.tora_regulator import (
    PAPER_K,
    ToraLinearModel,
    regulator_feedforward,
    regulator_state,
)
from frictionlab.reproductions import tora


@pytest.fixture(scope="module")
def quick_run() -> dict[str, Any]:
    artifacts: dict[str, Any] = {}
    result = tora.run(quick=True, artifacts=artifacts)
    result["_artifacts"] = artifacts
    return result


def test_closed_loop_eigenvalues_match_the_paper(quick_run: dict[str, Any]) -> None:
    ours = sorted(quick_run["closed_loop_eigenvalues"], key=lambda z: (z.real, z.imag))
    paper = sorted(tora.PAPER_EIGENVALUES, key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose(ours, paper, atol=1e-4)
    assert quick_run["comparison"][0]["holds"] is True


def test_design_model_equals_the_plant_linearisation() -> None:
    """The regulator's A, B (paper Section III) against the plant's complex-step linearisation."""
    rig = plants.Tora(variant="ideal")
    p = rig.params
    lin = ToraLinearModel.from_parameters(
        M_bar_kg=p.M_bar_kg, ml_kg_m=p.ml_kgm, J_kg_m2=p.J_kgm2, k_n_m=p.k_n_per_m
    )
    sys = rig.linearize(np.zeros(4), [0.0])
    np.testing.assert_allclose(lin.A, sys.A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lin.B[:, 0], sys.B[:, 0], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("amplitude_n", [15.0, 25.0])
def test_regulator_equations_hold_on_the_plant_model(amplitude_n: float) -> None:
    """ẋ = f(π(w), c(w), w1) from plants.Tora equals dπ/dt along the exosystem (e ≡ 0)."""
    rig = plants.Tora(variant="ideal")
    p = rig.params
    omega = 2 * math.pi
    h = 1e-6
    for t in np.linspace(0.0, 1.0, 11):
        w = amplitude_n * np.array([math.sin(omega * t), math.cos(omega * t)])
        pi = regulator_state(w, ml_kg_m=p.ml_kgm, omega_rad_s=omega)
        c = regulator_feedforward(w, ml_kg_m=p.ml_kgm, J_kg_m2=p.J_kgm2, omega_rad_s=omega)
        xdot = rig.dynamics(t, pi, [c], [w[0]])
        # dπ/dt by central differences along the exact exosystem solution.
        wp = amplitude_n * np.array([math.sin(omega * (t + h)), math.cos(omega * (t + h))])
        wm = amplitude_n * np.array([math.sin(omega * (t - h)), math.cos(omega * (t - h))])
        dpi = (
            regulator_state(wp, ml_kg_m=p.ml_kgm, omega_rad_s=omega)
            - regulator_state(wm, ml_kg_m=p.ml_kgm, omega_rad_s=omega)
        ) / (2 * h)
        np.testing.assert_allclose(xdot, dpi, atol=1e-6)
        assert abs(xdot[1]) <= 1e-9  # ë = 0 exactly: the arm's reaction cancels F_d


def test_feedback_only_oscillates_and_regulation_rejects(quick_run: dict[str, Any]) -> None:
    amps = quick_run["amplitudes"]
    for key in ("A15", "A25"):
        m = amps[key]
        assert m["e_peak_feedback_only_m"] > 0.02  # tens of mm without feedforward
        assert m["e_rms_regulated_m"] < m["e_rms_feedback_only_m"] / 5
        assert m["e_final_abs_m"] < 5e-3
    # Without the feedforward the loop is linear in A (friction is compensated at 90 %).
    ratio = amps["A25"]["e_peak_feedback_only_m"] / amps["A15"]["e_peak_feedback_only_m"]
    assert ratio == pytest.approx(25 / 15, rel=0.2)


def test_artifacts_and_comparison_rows(quick_run: dict[str, Any]) -> None:
    art = quick_run["_artifacts"]
    assert set(art) == {"switch_on_A15", "switch_on_A25"}
    traj = art["switch_on_A15"]
    assert traj.x.shape[1] == 6 and traj.t[-1] == pytest.approx(quick_run["t_final_s"])
    # Before switch-on the command is K·x plus the arm compensation: check one sample.
    k = 100
    y = traj.y[k]
    p = tora.tora_rig().params
    comp = 1.5 * (
        p.gear_coulomb_nm * np.clip(y[3] / 0.01, -1, 1)
        + (p.gear_viscous_nms_per_rad + p.arm_viscous_nms_per_rad) * y[3]
    )
    assert traj.u_requested[k, 0] == pytest.approx(float(np.asarray(PAPER_K) @ y) + comp)
    for row in quick_run["comparison"]:
        assert set(row) == {"quantity", "paper", "ours", "unit", "holds", "note"}
        assert row["holds"] in (True, False, None)
