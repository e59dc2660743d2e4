"""Regression tests for review findings outside the solver packages: one-line CLI errors for the
packages' own exceptions, run-log rows of the wrong length, discrete singular values at dt = 1."""

from __future__ import annotations

import numpy as np
import pytest

from frictionlab.cli import main


def test_unknown_controller_is_one_clear_line_not_a_traceback(capsys) -> None:
    code = main(["run", "pendulum", "--port", "loop://", "--controller", "no-such-law"])
    err = capsys.readouterr().err
    assert code == 2
    assert "no-such-law" in err and "Traceback" not in err


def test_run_log_refuses_a_row_of_the_wrong_length(tmp_path) -> None:
    from hw_io.runlog import Column, RunLogWriter, load_run_log

    cols = [Column("t", "t", "s"), Column("x", "y", "m"), Column("v", "y", "m/s")]
    with RunLogWriter(tmp_path / "a.fllog", cols) as log:
        with pytest.raises(ValueError, match="3 values"):
            log.append([1.0])  # would have been broadcast to [1, 1, 1]
        log.append([0.0, 1.0, 2.0])
    assert load_run_log(tmp_path / "a.fllog").data.tolist() == [[0.0, 1.0, 2.0]]


def test_singular_values_of_a_discrete_system_with_unit_sample_time() -> None:
    import control

    from viz.figures import singular_values

    sys = control.ss(0.5, 1.0, 1.0, 0.0, 1.0)  # dt = 1.0 == True in Python
    sv = singular_values(sys, [1.0])
    assert sv[0, 0] == pytest.approx(abs(1.0 / (np.exp(1j) - 0.5)), rel=1e-12)
