"""Controllers by name and from config files; the LQG design's certificates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from frictionlab.controller_registry import (
    REGISTRY,
    ControllerConfigError,
    UnknownController,
    available_controllers,
    build_controller,
    load_controller_config,
)


def test_unknown_name_lists_available_controllers() -> None:
    with pytest.raises(UnknownController) as info:
        build_controller("pendulum-pid-typo", sample_time_s=0.002)
    assert "pendulum-lqg" in info.value.available
    assert "pendulum-lqg" in str(info.value) and "pendulum-pid-typo" in str(info.value)


def test_misspelt_parameter_and_wrong_rig_are_refused() -> None:
    with pytest.raises(ControllerConfigError, match="unknown parameter") as info:
        build_controller("pendulum-lqg", sample_time_s=0.002, params={"q": [1, 1, 1, 1]})
    assert info.value.key == "q"
    with pytest.raises(ControllerConfigError, match="for rig 'pendulum'"):
        build_controller("pendulum-lqg", sample_time_s=0.002, rig="tora")


def test_every_available_entry_builds_a_controller_with_finite_output() -> None:
    for name in available_controllers():
        spec = REGISTRY[name]
        if name == "lti":
            params = {"A": [[0.5]], "B": [[1.0]], "C": [[2.0]], "D": [[0.0]]}
        else:
            params = {}
        dt = 0.01 if spec.rig == "macha" else 0.002
        c = build_controller(name, sample_time_s=dt, params=params)
        assert c.sample_time == pytest.approx(dt)
        n_y = getattr(c, "n_outputs", 1)
        u = np.asarray(
            c.step(0.0, np.zeros(n_y) if name != "macha-sliding-mode" else [1.1, 0, 0, 0])
        )
        assert np.all(np.isfinite(u))


def test_lti_entry_runs_the_given_matrices() -> None:
    c = build_controller(
        "lti", sample_time_s=0.1, params={"A": [[0.5]], "B": [[1.0]], "C": [[2.0]], "D": [[0.0]]}
    )
    assert [float(c.step(k * 0.1, [1.0])[0]) for k in range(3)] == [0.0, 2.0, 3.0]


def test_pendulum_lqg_design_is_stable_and_balances_the_linear_model() -> None:
    import plants
    from controllers.lqg import design_lqg

    plant = plants.get_rig("pendulum")
    d = design_lqg(plant, 0.002, Q=[100, 1, 50, 1], R=[0.1], V=[1e-6, 1e-8, 1e-4])
    assert d.spectral_radius < 1.0
    # Open loop is unstable (the pendulum falls): the certificate above is not trivial.
    lin = plant.linearize(np.zeros(4), np.zeros(1))
    assert np.max(np.linalg.eigvals(np.asarray(lin.A)).real) > 1.0
    # LQR optimality: F solves the DARE's stationarity condition (R + BᵀPB) F = BᵀPA.
    import control
    import scipy.linalg

    sysd = control.c2d(control.ss(lin.A, np.asarray(lin.B)[:, :1], lin.C, 0), 0.002)
    A, B = np.asarray(sysd.A), np.asarray(sysd.B)
    P = scipy.linalg.solve_discrete_are(A, B, np.diag([100, 1, 50, 1.0]), np.array([[0.1]]))
    np.testing.assert_allclose((0.1 + B.T @ P @ B) @ d.F, B.T @ P @ A, rtol=1e-9)


def test_config_files_toml_and_json(tmp_path: Path) -> None:
    toml = tmp_path / "lqg.toml"
    toml.write_text(
        '[controller]\nname = "pendulum-lqg"\nrate_hz = 250\n[controller.params]\nR = [0.5]\n'
    )
    cfg = load_controller_config(toml)
    assert (cfg.name, cfg.rate_hz, dict(cfg.params), cfg.source) == (
        "pendulum-lqg",
        250.0,
        {"R": [0.5]},
        str(toml),
    )
    c = build_controller(cfg.name, sample_time_s=1 / cfg.rate_hz, params=cfg.params)
    assert c.sample_time == pytest.approx(0.004)
    js = tmp_path / "c.json"
    js.write_text(json.dumps({"controller": {"name": "lti", "params": {"A": [[0.0]]}}}))
    assert load_controller_config(js).params == {"A": [[0.0]]}
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\nname = "x"\nrte_hz = 5\n')
    with pytest.raises(ControllerConfigError, match="rte_hz"):
        load_controller_config(bad)
    with pytest.raises(ControllerConfigError, match=r"controller\.name"):
        (tmp_path / "empty.toml").write_text("")
        load_controller_config(tmp_path / "empty.toml")


@pytest.mark.parametrize("bad", [-1.0, 0.0, float("nan"), "fast"])
def test_bad_sample_time_is_blamed_on_sample_time_s(bad) -> None:
    # Review: the error named rate_hz, which build_controller does not take.
    with pytest.raises(ControllerConfigError) as e:
        build_controller("lti", sample_time_s=bad, params={"A": [[0.5]], "B": [[1.0]]})
    assert e.value.key == "sample_time_s"
    assert f"expected a finite loop period > 0 [s]; got {bad!r}" in str(e.value)


def test_lti_design_that_is_not_an_npz_says_so(tmp_path: Path) -> None:
    # Review: numpy's "allow_pickle" message came through for a text file.
    text = tmp_path / "K.toml"
    text.write_text("A = 1\n")
    with pytest.raises(ControllerConfigError) as e:
        build_controller("lti", sample_time_s=0.01, params={"design": str(text)})
    msg = str(e.value)
    assert e.value.key == "design" and "allow_pickle" not in msg
    assert f"{str(text)!r} is not an .npz archive" in msg and "expected a design file" in msg
    missing = tmp_path / "nope.npz"
    with pytest.raises(ControllerConfigError, match=r"design: expected a design file .*does not"):
        build_controller("lti", sample_time_s=0.01, params={"design": str(missing)})
