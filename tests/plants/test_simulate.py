"""simulate(): sampling and ZOH, saturation, sensors and seeds, trajectory files, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import plants
from controllers import NonFiniteCommand


class _Recorder:
    """A controller that returns a scripted command and remembers what it saw."""

    def __init__(self, sample_time, command):
        self.sample_time = sample_time
        self.command = command
        self.seen: list[tuple[float, np.ndarray]] = []

    def reset(self):
        self.seen.clear()

    def step(self, t, y):
        self.seen.append((t, np.array(y)))
        return np.atleast_1d(self.command(t) if callable(self.command) else self.command)


def test_zero_order_hold_and_sampling_instants():
    rig = plants.Tora()
    ctrl = _Recorder(0.02, lambda t: [np.sin(5 * t)])
    traj = plants.simulate(rig, ctrl, 0.5, dt=1e-3)
    np.testing.assert_allclose(traj.t, np.arange(26) * 0.02, atol=1e-12)
    assert [t for t, _ in ctrl.seen] == pytest.approx(list(traj.t))
    # The physics with u held over each sample equals RigSimulation driven by hand.
    sim = plants.RigSimulation(rig, dt=1e-3)
    for k in range(25):
        sim.advance(traj.u[k], 0.02)
    np.testing.assert_array_equal(sim.x, traj.x[-1])


def test_saturation_is_applied_and_requested_command_kept():
    rig = plants.CartPendulum()
    traj = plants.simulate(rig, _Recorder(0.01, [25.0]), 0.05)
    assert np.all(traj.u_requested == 25.0)
    assert np.all(traj.u == rig.input_limits[1])
    unsat = plants.simulate(rig, _Recorder(0.01, [25.0]), 0.05, saturate=False)
    assert np.all(unsat.u == 25.0)


def test_same_seed_same_trajectory_other_seed_differs():
    rig = plants.CartPendulum()
    kw = dict(x0=[0.01, 0.0, 0.0, 0.0], sensors="default")
    a = plants.simulate(rig, _Recorder(0.01, [0.0]), 0.3, seed=7, **kw)
    b = plants.simulate(rig, _Recorder(0.01, [0.0]), 0.3, seed=7, **kw)
    c = plants.simulate(rig, _Recorder(0.01, [0.0]), 0.3, seed=8, **kw)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)
    # Noise only on the measurement: the physics is the same.
    np.testing.assert_array_equal(a.x, c.x)
    # The measurement error is of the sensor model's size (1 mrad RVDT noise).
    err = a.y[:, 0] - a.x[:, 0]
    assert 3e-4 < np.std(err) < 3e-3


def test_quantisation_of_the_tora_encoder():
    rig = plants.Tora()
    traj = plants.simulate(
        rig, _Recorder(0.01, [0.0]), 0.2, x0=[0.0123456, 0, 0, 0], sensors="default", seed=1
    )
    counts = traj.y[:, 0] / 1e-6
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_disturbance_callable_and_constant():
    rig = plants.Tora()
    dist = plants.Tora.exosystem_disturbance(15.0)
    traj = plants.simulate(rig, _Recorder(0.01, [0.0]), 0.5, disturbance=dist)
    np.testing.assert_allclose(traj.d[:, 0], 15.0 * np.sin(2 * np.pi * traj.t), atol=1e-12)
    const = plants.simulate(rig, _Recorder(0.01, [0.0]), 3.0, disturbance=[5.0])
    assert np.all(const.d == 5.0)
    assert const.x[:, 0].max() > 0.9 * 5.0 / 500.0  # pushed towards F/k (undamped overshoot)


def test_trajectory_save_load_round_trip(tmp_path):
    rig = plants.Tora(variant="hbridge")
    traj = plants.simulate(rig, _Recorder(0.01, [0.5]), 1.0, x0=[0.02, 0, 0, 0, 0, 0], seed=3)
    assert traj.events  # the file must carry events too
    path = traj.save(tmp_path / "run.npz")
    back = plants.Trajectory.load(path)
    for name in ("t", "x", "u", "u_requested", "y", "d"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.events == traj.events
    assert back.state_names == traj.state_names and back.output_names == traj.output_names
    assert back.meta == traj.meta
    assert back.meta["params"]["k_n_per_m"] == 500.0 and back.meta["variant"] == "hbridge"


def test_column_by_name():
    traj = plants.simulate(plants.CartPendulum(), _Recorder(0.01, [1.0]), 0.1)
    np.testing.assert_array_equal(traj.column("x_dot"), traj.x[:, 3])
    np.testing.assert_array_equal(traj.column("x_dot", kind="output"), traj.y[:, 2])
    np.testing.assert_array_equal(traj.column("u"), traj.u[:, 0])
    with pytest.raises(KeyError, match="no signal 'theta'"):
        traj.column("theta")


def test_sample_time_must_be_a_multiple_of_dt():
    with pytest.raises(plants.SampleTimeMismatch, match=r"sample_time=0.0025 s") as info:
        plants.simulate(plants.Tora(), _Recorder(0.0025, [0.0]), 0.1, dt=1e-3)
    assert info.value.dt_s == 1e-3
    with pytest.raises(plants.SampleTimeMismatch):
        plants.simulate(plants.Tora(), _Recorder(0.0005, [0.0]), 0.1, dt=1e-3)


def test_non_finite_and_misshapen_commands_are_refused():
    with pytest.raises(NonFiniteCommand):
        plants.simulate(plants.Tora(), _Recorder(0.01, [np.nan]), 0.1)
    with pytest.raises(ValueError, match=r"expected \(1,\)"):
        plants.simulate(plants.Tora(), _Recorder(0.01, [0.0, 1.0]), 0.1)


def test_bad_arguments_name_themselves():
    rig = plants.Tora()
    with pytest.raises(plants.InvalidSignal, match=r"x0 must be shape \(4,\)"):
        plants.simulate(rig, _Recorder(0.01, [0.0]), 0.1, x0=[0.0, 0.0])
    with pytest.raises(plants.InvalidSignal, match="x0 must be finite"):
        plants.RigSimulation(rig, x0=[np.nan, 0, 0, 0])
    with pytest.raises(plants.InvalidSignal, match="dt must be"):
        plants.RigSimulation(rig, dt=-1e-3)
    with pytest.raises(plants.InvalidSignal, match="duration_s must be an integer multiple"):
        plants.RigSimulation(rig).advance([0.0], 0.0105)
    with pytest.raises(plants.InvalidSignal, match=r"disturbance\(t=0\) must be"):
        plants.simulate(rig, _Recorder(0.01, [0.0]), 0.1, disturbance=lambda t, x: [0.0, 1.0])
    with pytest.raises(TypeError, match="has no 'sample_time'"):
        plants.simulate(rig, object(), 0.1)
    with pytest.raises(plants.InvalidSignal, match="sensors"):
        plants.simulate(rig, _Recorder(0.01, [0.0]), 0.1, sensors="noisy")


def test_sensor_lag_step_response_is_the_analytic_exponential():
    # A true value at 1 from a filter at 0: y_f(t) = 1 - exp(-t / tau) at every step,
    # whatever the step length (the FOH solution is exact for a constant input).
    tau = 1.59e-3
    suite = plants.SensorSuite((plants.SensorChannel(lag_time_constant_s=tau),))
    for h in (1e-4, 1e-3, 5e-3):
        lags = plants.SensorLags(suite, np.array([0.0]))
        for k in range(1, 40):
            lags.update(np.array([1.0]), np.array([1.0]), h)
            assert abs(lags.value[0] - (1.0 - np.exp(-k * h / tau))) < 1e-14
    # A ramp y = t: after the transient the filter trails by tau (y_f = t - tau (1 - e^-t/tau)).
    lags = plants.SensorLags(suite, np.array([0.0]))
    h = 1e-4
    for k in range(200):
        lags.update(np.array([k * h]), np.array([(k + 1) * h]), h)
    t = 200 * h
    assert abs(lags.value[0] - (t - tau * (1.0 - np.exp(-t / tau)))) < 1e-14


def test_pendulum_tacho_lag_in_the_simulator():
    # The measured cart speed is the lag of the true one integrated at the physics rate:
    # replay the lag offline on the physics-rate states and compare.
    from plants.pendulum import TACHO_LAG_S

    rig = plants.CartPendulum(input_form="force")
    ideal = plants.SensorSuite(tuple(plants.SensorChannel() for _ in range(3)))
    suite = ideal.with_lag(2, TACHO_LAG_S)
    assert suite.has_lag and not suite.is_ideal
    assert rig.default_sensors(tacho_lag_s=TACHO_LAG_S).channels[2].lag_time_constant_s > 0
    sim = plants.RigSimulation(rig, x0=[np.pi, 0.0, 0.0, 0.0], sensors=suite, friction=False)
    speeds, measured = [0.0], []
    for _ in range(30):
        sim.advance([5.0], 1e-3)
        speeds.append(float(sim.x[3]))
        measured.append(float(sim.measure()[2]))
    lag = plants.SensorLags(suite, np.zeros(3))
    for k in range(30):
        lag.update(np.array([0, 0, speeds[k]]), np.array([0, 0, speeds[k + 1]]), 1e-3)
        assert abs(measured[k] - lag.value[0]) < 1e-15
    # The lag trails the accelerating cart by about a tau (ramp response after the transient).
    accel = (speeds[-1] - speeds[-2]) / 1e-3
    assert abs((speeds[-1] - measured[-1]) / (accel * TACHO_LAG_S) - 1.0) < 0.05
    # simulate() and simulate_batch() give the same lagged measurements.
    ctrl = plants.OpenLoop([5.0], 0.01)
    one = plants.simulate(rig, ctrl, 0.1, x0=[np.pi, 0, 0, 0], sensors=suite, friction=False)
    batch = plants.simulate_batch(
        rig, 0.1, u=[5.0], x0_batch=np.array([[np.pi, 0, 0, 0]]), sensors=suite, friction=False
    )
    np.testing.assert_allclose(batch.y[0], one.y, rtol=0, atol=1e-12)
    assert one.y[-1, 2] < one.x[-1, 3]
