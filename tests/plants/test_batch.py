"""simulate_batch() reproduces simulate() trajectory by trajectory."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import plants
from controllers.state_feedback import StateFeedbackController, pendulum_lqr
from plants.events import EventKind


def _assert_same(batch: plants.BatchTrajectory, i: int, single: plants.Trajectory) -> None:
    # The batch evaluates the same formulas with numpy instead of math: equal to rounding.
    np.testing.assert_allclose(batch.x[i], single.x, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(batch.u[i], single.u, rtol=1e-9, atol=1e-9)
    got = [(e.joint, e.kind) for e in batch.events[i]]
    assert got == [(e.joint, e.kind) for e in single.events]
    np.testing.assert_allclose(
        [e.t for e in batch.events[i]], [e.t for e in single.events], atol=1e-9
    )


def test_pendulum_lqr_batch_with_friction_variations_equals_single_runs():
    rig = plants.CartPendulum()
    design = pendulum_lqr(rig)
    params = [
        dataclasses.replace(rig.params, coulomb_force_n=fc, breakaway_force_n=1.3 * fc)
        for fc in (1.0, 3.0, 5.0)
    ]
    x0 = np.array([[0.05, 0, 0, 0], [-0.03, 0.1, 0.05, 0], [0.02, 0, -0.1, 0.2]])
    batch = plants.simulate_batch(
        rig, 3.0, controller=design.controller, params_batch=params, x0_batch=x0
    )
    assert batch.x.shape == (3, 301, 4)
    for i in range(3):
        single = plants.simulate(
            rig.with_params(**vars(params[i])), design.controller, 3.0, x0=x0[i]
        )
        _assert_same(batch, i, single)
    assert all(len(e) > 0 for e in batch.events)  # stick-slip really happened


def test_macha_two_friction_joints_batch_equals_single():
    rig = plants.Macha()
    x0 = np.array([[1.0, 0.08, 0.0, 0.0], [0.6, -0.02, 0.1, 0.0], [1.4, 0.0, 0.0, 0.0]])
    u = np.array([[rig.holding_force(x)] for x in x0]) + np.array([[0.0], [2.0], [8.0]])
    batch = plants.simulate_batch(rig, 1.0, u=u, x0_batch=x0)
    for i in range(3):
        single = plants.simulate(rig, plants.OpenLoop(u[i], 0.01), 1.0, x0=x0[i])
        _assert_same(batch, i, single)
    kinds = {e.kind for events in batch.events for e in events}
    assert EventKind.SLIP in kinds and EventKind.STICK in kinds


def test_tora_hbridge_batch_of_controllers_equals_single():
    rig = plants.Tora(variant="hbridge")
    K = np.array([[29.0, -1.5, -11.0, -1.9]])
    ctrls = [
        StateFeedbackController(
            -K * g, 0.01, state_names=rig.output_names, output_names=rig.output_names
        )
        for g in (0.5, 1.0)
    ]
    x0 = [[0.03, 0, 0, 0, 0, 0], [-0.02, 0, 0.1, 0, 0.1, 0]]
    dist = plants.Tora.exosystem_disturbance(15.0)
    batch = plants.simulate_batch(
        rig, 1.0, controller=ctrls, x0_batch=x0, disturbance=lambda t, X: dist(t, X[0])
    )
    for i in range(2):
        single = plants.simulate(rig, ctrls[i], 1.0, x0=x0[i], disturbance=dist)
        _assert_same(batch, i, single)


def test_batch_gains_on_one_controller_and_trajectory_extraction(tmp_path):
    rig = plants.Tora()
    K = np.array([[29.0, -1.5, -11.0, -1.9]])
    gains = np.stack([-K, -0.5 * K])
    ctrl = StateFeedbackController(gains, 0.01)
    batch = plants.simulate_batch(rig, 2.0, controller=ctrl, x0_batch=[[0.02, 0, 0, 0]] * 2)
    for i, g in enumerate((1.0, 0.5)):
        single = plants.simulate(
            rig, StateFeedbackController(-K * g, 0.01), 2.0, x0=[0.02, 0, 0, 0]
        )
        _assert_same(batch, i, single)
    traj = batch.trajectory(1)
    assert traj.meta["batch_index"] == 1
    back = plants.Trajectory.load(traj.save(tmp_path / "one.npz"))
    np.testing.assert_array_equal(back.x, batch.x[1])


def test_batch_bad_input():
    rig = plants.Tora()
    with pytest.raises(plants.InvalidSignal, match="x0_batch must be shape"):
        plants.simulate_batch(rig, 0.1, x0_batch=np.zeros((2, 3)))
    with pytest.raises(plants.InvalidSignal, match="equal batch sizes"):
        plants.simulate_batch(rig, 0.1, x0_batch=np.zeros((2, 4)), params_batch=[rig.params] * 3)
    with pytest.raises(plants.InvalidSignal, match=r"params_batch\[0\] must be a ToraParams"):
        plants.simulate_batch(rig, 0.1, params_batch=[plants.MachaParams()])
    with pytest.raises(plants.SampleTimeMismatch):
        plants.simulate_batch(rig, 0.1, x0_batch=np.zeros((2, 4)), sample_time=0.0015)
    with pytest.raises(TypeError, match="step_batch"):
        plants.simulate_batch(
            rig, 0.1, x0_batch=np.zeros((2, 4)), controller=plants.OpenLoop([0.0])
        )


@pytest.mark.parametrize("t_final", [0.0, -0.5, float("nan"), "long"])
def test_simulate_batch_rejects_a_t_final_that_is_not_positive(t_final):
    # As plants.simulate does: the error names t_final and says what was expected.
    rig = plants.Tora()
    with pytest.raises(plants.InvalidSignal, match=r"t_final.*positive.*seconds") as info:
        plants.simulate_batch(rig, t_final, x0_batch=np.zeros((2, 4)))
    assert repr(t_final) in str(info.value)
    with pytest.raises(plants.InvalidSignal, match=r"^t_final"):
        plants.simulate(rig, plants.OpenLoop([0.0]), t_final)


@pytest.mark.parametrize("sample_time", [-1, 0.0, float("inf"), None])
def test_open_loop_batch_names_sample_time_in_its_error(sample_time):
    rig = plants.Tora()
    with pytest.raises(plants.InvalidSignal, match=r"^sample_time .*positive") as info:
        plants.simulate_batch(rig, 0.1, x0_batch=np.zeros((2, 4)), sample_time=sample_time)
    assert "controller" not in str(info.value)
