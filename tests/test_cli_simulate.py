"""``frictionlab simulate`` through ``frictionlab.cli.main`` (output checked, not just run)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import plants
from frictionlab.cli import main


def test_pendulum_json_summary_matches_a_direct_simulation(capsys):
    assert main(["simulate", "pendulum", "--t-final", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    from controllers.state_feedback import pendulum_lqr

    rig = plants.CartPendulum()
    traj = plants.simulate(rig, pendulum_lqr(rig).controller, 2.0, x0=[0.05, 0, 0, 0])
    assert out["rig"] == "pendulum" and out["t_final_s"] == pytest.approx(2.0)
    assert out["final_state"]["alpha"] == pytest.approx(traj.x[-1, 0], abs=1e-12)
    assert out["peak_abs"]["alpha"] == pytest.approx(0.05)  # it starts at the peak
    assert out["events"]["stick"] == len(traj.stick_events())
    # Peak to peak, the same measure as the pendulum reproduction's limit_cycle_mm.
    lc = out["limit_cycle_peak_to_peak"]
    tail = traj.t >= 1.0
    assert lc["x_m"] == pytest.approx(traj.x[tail, 2].max() - traj.x[tail, 2].min())
    assert lc["alpha_rad"] == pytest.approx(traj.x[tail, 0].max() - traj.x[tail, 0].min())
    assert abs(out["final_state"]["alpha"]) < 0.05  # stabilised
    assert out["soft_limits_exceeded"] == {"alpha": False, "x": False}


def test_tora_hbridge_text_summary_and_save(capsys, tmp_path):
    path = tmp_path / "tora.npz"
    code = main(["simulate", "tora", "--variant", "hbridge", "--t-final", "1", "--save", str(path)])
    assert code == 0
    text = capsys.readouterr().out
    assert "tora: 101 samples" in text and "events:" in text and "stick" in text
    traj = plants.Trajectory.load(path)
    assert traj.x.shape == (101, 6) and traj.meta["variant"] == "hbridge"


def test_macha_open_loop_holds_the_beam(capsys):
    assert main(["simulate", "macha", "--t-final", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["final_state"] == {"x": 1.1, "theta": 0.0, "x_dot": 0.0, "theta_dot": 0.0}


def test_macha_open_loop_from_a_tilted_moving_beam_leaves_its_soft_limits(capsys):
    # Start tilted by 0.2 rad and turning: the cart slides down off the beam end (x < 0) and
    # the beam passes 0.5 rad; the summary must say so.
    assert main(["simulate", "macha", "--t-final", "2", "--x0", "0.3", "0.2", "0", "0.5"]) == 0
    text = capsys.readouterr().out
    assert "soft limits exceeded: x, theta" in text


def test_bad_x0_length_is_a_clear_error(capsys):
    assert main(["simulate", "tora", "--x0", "0.1", "0"]) == 2
    err = capsys.readouterr().err
    assert "--x0 must have 4 values" in err


def test_bad_dt_for_the_sample_time(capsys):
    assert main(["simulate", "tora", "--dt", "0.003", "--t-final", "0.1"]) == 2
    assert "integer multiple of dt" in capsys.readouterr().err


def test_macha_with_end_stops_stays_on_the_beam(capsys):
    # The run that leaves the beam above, with the beam's ends as hard stops: the cart bounces
    # at x = 0 instead (impacts counted), and the restitution reaches the trajectory.
    argv = ["simulate", "macha", "--t-final", "2", "--x0", "0.3", "0.2", "0", "0.5"]
    assert main([*argv, "--end-stops", "--restitution", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["events"]["impact"] >= 1
    assert out["soft_limits_exceeded"]["x"] is False
    assert main([*argv, "--restitution", "0.2"]) == 2
    assert "--restitution needs --end-stops" in capsys.readouterr().err


def test_tora_motor_encoder_option(capsys, tmp_path):
    path = tmp_path / "tora.npz"
    argv = ["simulate", "tora", "--variant", "hbridge", "--arm-encoder", "motor"]
    assert main([*argv, "--t-final", "0.5", "--save", str(path)]) == 0
    traj = plants.Trajectory.load(path)
    assert traj.output_names == ("e", "e_dot", "phi", "phi_dot")
    np.testing.assert_array_equal(traj.y[:, 2], traj.x[:, 4])
