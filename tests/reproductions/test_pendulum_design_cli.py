"""``frictionlab design pendulum``: JSON output, the saved controller, bad input."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from frictionlab.cli import main
from frictionlab.reproductions.pendulum import design_plant
from lmi_design.search import closed_loop_norm


def test_design_json_and_saved_controller_certify(tmp_path, capsys) -> None:
    path = tmp_path / "K_dist.npz"
    code = main(
        [
            "design",
            "pendulum",
            "--design",
            "disturbance",
            "--rtol",
            "5e-2",
            "--json",
            "--save",
            str(path),
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["certified"] is True
    assert out["closed_loop_norm"] <= 1.0 and out["controller_order"] >= 4
    assert out["theta_design"] <= out["theta"]
    saved = np.load(path)
    K = control.ss(saved["A"], saved["B"], saved["C"], saved["D"])
    assert K.nstates == out["controller_order"]
    # The saved K, re-read, certifies on the plant it was designed for.
    gp = design_plant("disturbance", float(saved["theta"]))
    assert closed_loop_norm(gp, K) == pytest.approx(out["closed_loop_norm"], rel=1e-6)


def test_design_rejects_bad_rtol(capsys) -> None:
    assert main(["design", "pendulum", "--rtol", "2"]) == 2
    assert "--rtol must be in (0, 1)" in capsys.readouterr().err


def test_design_riccati_table(capsys) -> None:
    code = main(
        ["design", "pendulum", "--design", "combined", "--method", "riccati", "--rtol", "5e-2"]
    )
    out = capsys.readouterr().out
    assert code == 0
    rows = dict(line.split(None, 1) for line in out.strip().splitlines())
    assert rows["method"].strip() == "riccati" and rows["certified"].strip() == "True"
    assert float(rows["closed_loop_norm"]) <= 1.0
    assert 0.02 < float(rows["theta"]) < 0.05
