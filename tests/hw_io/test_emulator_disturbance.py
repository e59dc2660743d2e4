"""The emulator produces the TORA exosystem force F_d = A sin(ω t) from the first arm, exactly as
the simulator applies it (the H-bridge's low-level loop makes it on the real rig)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plants
from hw_io.emulator import EmulatorConfig, RigEmulator


def test_harmonic_disturbance_drives_the_tora_like_the_simulator() -> None:
    config = EmulatorConfig(
        "tora", disturbance_amplitude=15.0, hold_until_armed=False, sensors=False
    )
    emu = RigEmulator(config, channel=None)  # physics only: no link needed for this check
    emu._advance_to(1.0)
    rig = plants.Tora()
    ref = plants.RigSimulation(rig, dt=emu.physics_dt_s)
    ref.advance([0.0], 1.0, rig.exosystem_disturbance(15.0, 2 * math.pi))
    np.testing.assert_allclose(emu.sim.x, ref.x, rtol=1e-12, atol=1e-12)
    assert abs(emu.sim.x[0]) > 1e-3  # the force really moved the cart


def test_disturbance_values_are_checked() -> None:
    with pytest.raises(ValueError, match="disturbance_amplitude"):
        EmulatorConfig("tora", disturbance_amplitude=-1.0)
    with pytest.raises(ValueError, match="disturbance_omega_rad_s"):
        EmulatorConfig("tora", disturbance_amplitude=1.0, disturbance_omega_rad_s=0.0)
