"""Energy conservation of the frictionless models under the default RK4 step (dt = 1 ms)."""

from __future__ import annotations

import numpy as np

import plants


def _energy_drift(rig, x0, t_final=10.0, dt=1e-3):
    sim = plants.RigSimulation(rig, x0=x0, dt=dt, friction=False)
    model = sim.model
    e0 = model.energy(x0)
    worst, excursion = 0.0, np.zeros(rig.n_states)
    for _ in range(round(t_final / 0.01)):
        sim.advance(np.zeros(rig.n_inputs), 0.01)
        worst = max(worst, abs(model.energy(sim.x) - e0))
        excursion = np.maximum(excursion, np.abs(sim.x - np.asarray(x0)))
    return worst / e0, excursion


def test_frictionless_pendulum_conserves_energy():
    # Force input: the voltage form's back-EMF damping would dissipate energy.
    # The rod falls from near upright and whirls: large angles and speeds over 10 s.
    rel, excursion = _energy_drift(plants.CartPendulum(input_form="force"), [0.3, 0.0, 0.0, 0.2])
    assert rel < 1e-6
    assert excursion[0] > 3.0  # it really swung down past horizontal


def test_frictionless_tora_conserves_energy():
    rel, excursion = _energy_drift(plants.Tora(), [0.05, 0.0, 0.0, 2.0])
    assert rel < 1e-6
    assert excursion[2] > 0.5 and excursion[0] > 0.05


def test_frictionless_macha_conserves_energy():
    rig = plants.Macha()
    rel, _ = _energy_drift(rig, [1.0, 0.05, 0.0, 0.0], t_final=3.0)
    assert rel < 1e-6


def test_friction_dissipates_energy():
    rig = plants.CartPendulum(input_form="force")
    sim = plants.RigSimulation(rig, x0=[np.pi, 0.0, 0.0, 0.5])  # hanging, cart moving
    e0 = rig.energy(sim.x)
    sim.advance([0.0], 2.0)
    assert rig.energy(sim.x) < e0 - 0.05
