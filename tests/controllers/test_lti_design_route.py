"""design --save → lti config → a run: the saved continuous K is discretised at the loop rate.

Repro /tmp/review/design_to_run.sh: the file held a continuous K labelled u[0..2]/y[0] with no
sample time; fed to ``lti`` as discrete matrices it commanded −99 V on sample 1. Now the file
says what it is (continuous, dt = 0, signal names, rig), ``lti`` takes ``design = FILE`` and
discretises it by Tustin (lmi_design.discretize_controller), and continuous matrices given as
discrete are refused.
"""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest

import plants
from controllers import LTIController
from frictionlab.cli import main
from frictionlab.controller_registry import (
    ControllerConfigError,
    build_controller,
    load_controller_config,
)
from frictionlab.design_file import load_design, save_design
from lmi_design import discretize_controller

TS = 0.002  # loop period [s] (500 Hz, the run command's default)
MEASURED = ("alpha", "x", "x_dot")


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A coarse (rtol 0.2, a few seconds) combined design saved by the CLI."""
    path = tmp_path_factory.mktemp("design") / "K.npz"
    code = main(
        ["design", "pendulum", "--design", "combined", "--rtol", "0.2", "--save", str(path)]
    )
    assert code == 0  # certified
    return path


def _run(controller: LTIController, t_final: float = 2.0) -> plants.Trajectory:
    rig = plants.get_rig("pendulum")
    controller.reset()
    return plants.simulate(rig, controller, t_final, x0=[0.05, 0.0, 0.0, 0.0], sensors="ideal")


def test_design_file_records_what_it_holds(saved: Path) -> None:
    d = load_design(saved)
    assert d.is_continuous and d.K.dt == 0
    assert d.inputs == MEASURED and d.outputs == ("u",) and d.rig == "pendulum"
    assert d.meta["design"] == "combined" and d.meta["convention"] == "u = K y"
    assert d.meta["closed_loop_norm"] <= 1.0  # certified ‖T_zw‖∞ ≤ 1


def test_saved_design_runs_as_lti_and_matches_the_python_controller(
    saved: Path, tmp_path: Path
) -> None:
    config = tmp_path / "lti.json"
    # A relative file name is looked up beside the config file.
    (tmp_path / "K.npz").write_bytes(saved.read_bytes())
    config.write_text(json.dumps({"controller": {"name": "lti", "params": {"design": "K.npz"}}}))
    chosen = load_controller_config(config)
    loaded = build_controller(
        chosen.name, sample_time_s=TS, params=chosen.params, rig="pendulum", source=chosen.source
    )
    raw = np.load(saved)
    K_c = control.ss(raw["A"], raw["B"], raw["C"], raw["D"])  # the same K, by hand
    reference = LTIController(discretize_controller(K_c, TS))
    for name in "ABCD":  # Tustin at the loop rate, nothing else
        assert np.array_equal(getattr(loaded, name), getattr(reference, name))
    assert loaded.sample_time == TS

    a, b = _run(loaded), _run(reference)
    assert np.all(np.isfinite(a.x)) and np.all(np.isfinite(a.u))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.x, b.x)
    # It balances: with the cart's dry friction the loop settles into a limit cycle (the
    # paper's subject), here within ±45 mrad in the last second (38 measured), below the 50 mrad start,
    # with commands inside the ±10 V amplifier limit (not the −99 V of the raw matrices).
    assert np.max(np.abs(a.x[-500:, 0])) < 0.045
    assert np.max(np.abs(a.u)) < 10.0


def test_continuous_matrices_given_as_discrete_are_refused(saved: Path) -> None:
    raw = np.load(saved)
    params = {k: raw[k].tolist() for k in "ABCD"}
    # The reviewer's hand-over (no dt): refused by the state growth it would have per sample.
    with pytest.raises(ControllerConfigError, match=r"continuous-time matrices") as info:
        build_controller("lti", sample_time_s=TS, params=params, rig="pendulum")
    assert info.value.key == "A" and "spectral radius" in str(info.value)
    with pytest.raises(ControllerConfigError, match=r"continuous-time \(dt = 0\)") as info:
        build_controller("lti", sample_time_s=TS, params={**params, "dt": 0.0}, rig="pendulum")
    assert info.value.key == "dt" and "design = " in str(info.value)


def _small_K(n_y: int = 3, n_u: int = 1, dt: float = 0.0) -> control.StateSpace:
    return control.ss([[-5.0]], np.ones((1, n_y)), np.ones((n_u, 1)), np.zeros((n_u, n_y)), dt)


def test_signal_names_counts_and_rig_are_checked(tmp_path: Path) -> None:
    swapped = save_design(
        tmp_path / "swapped", _small_K(), inputs=("x", "alpha", "x_dot"), outputs=("u",)
    )
    with pytest.raises(ControllerConfigError, match=r"\['x', 'alpha', 'x_dot'\].*\['alpha', 'x'"):
        build_controller("lti", sample_time_s=TS, params={"design": str(swapped)}, rig="pendulum")
    two = save_design(tmp_path / "two", _small_K(2), inputs=("alpha", "x"), outputs=("u",))
    with pytest.raises(ControllerConfigError, match=r"K takes 2 measurements.*measures 3"):
        build_controller("lti", sample_time_s=TS, params={"design": str(two)}, rig="pendulum")
    tora = save_design(tmp_path / "t", _small_K(), inputs=MEASURED, outputs=("u",), rig="tora")
    with pytest.raises(ControllerConfigError, match=r"designed for rig 'tora', not 'pendulum'"):
        build_controller("lti", sample_time_s=TS, params={"design": str(tora)}, rig="pendulum")
    # Without --rig the file's own rig is checked against.
    ok = save_design(tmp_path / "ok", _small_K(), inputs=MEASURED, outputs=("u",), rig="pendulum")
    c = build_controller("lti", sample_time_s=TS, params={"design": str(ok), "prewarp_rad_s": 5.0})
    # Pre-warped Tustin: s ↦ c(z − 1)/(z + 1) with c = ω_p/tan(ω_p T/2), so the pole s = −5
    # goes to z = (c − 5)/(c + 5).
    c_w = 5.0 / np.tan(5.0 * TS / 2)
    assert float(c.A[0, 0]) == pytest.approx((c_w - 5.0) / (c_w + 5.0), rel=1e-12)


def test_discrete_design_must_match_the_loop_rate_and_old_files_are_refused(
    tmp_path: Path,
) -> None:
    d = save_design(tmp_path / "d", _small_K(dt=0.01), inputs=MEASURED, outputs=("u",))
    with pytest.raises(ControllerConfigError, match=r"discrete at dt = 0.01 s.*0.002 s"):
        build_controller("lti", sample_time_s=TS, params={"design": str(d)}, rig="pendulum")
    c = build_controller("lti", sample_time_s=0.01, params={"design": str(d)}, rig="pendulum")
    assert c.sample_time == 0.01 and float(c.A[0, 0]) == -5.0  # taken as it is
    old = tmp_path / "old.npz"  # the format before this fix: no time domain, dt, names
    np.savez(old, A=[[-5.0]], B=[[1.0, 1.0, 1.0]], C=[[1.0]], D=[[0.0, 0.0, 0.0]])
    with pytest.raises(ControllerConfigError, match=r"missing.*re-save it") as info:
        build_controller("lti", sample_time_s=TS, params={"design": str(old)}, rig="pendulum")
    assert info.value.key == "design"
    with pytest.raises(ControllerConfigError, match=r"either design .* or A/B/C/D"):
        build_controller(
            "lti", sample_time_s=TS, params={"design": str(d), "A": [[0.5]]}, rig="pendulum"
        )
